"""Subcommands of the ``flycast`` command, one module per area.

Each module defines ``register(subparsers)``, which adds its subparsers and
sets ``func`` (a callable ``args -> int``) on each. :mod:`flycast_analysis.cli`
imports only the module of the subcommand being run (``COMMANDS`` maps each
subcommand to its module and its one-line help), so that ``flycast --help`` and
``flycast analyze`` do not pay for scipy.signal, matplotlib or numba at start.
"""

COMMAND_MODULES = (
    "flycast_analysis.commands.sim",  # simulate, modes
    "flycast_analysis.commands.export",  # export-motive
    "flycast_analysis.commands.motive",  # inspect
    "flycast_analysis.commands.analyze",  # analyze
    "flycast_analysis.commands.shape",  # shape, check-trajectory
    "flycast_analysis.commands.study",  # study iterations|sweep|terminal-angle|rebound|...
    "flycast_analysis.commands.trials",  # make-trial, reject (workflow helpers)
    "flycast_analysis.commands.report",  # tables, report
    "flycast_analysis.commands.config",  # check-config
    "flycast_analysis.commands.analyze_batch",  # analyze-batch (workflow.analyze_batch)
    "flycast_analysis.commands.export_trajectory",  # export-trajectory (robot controller files)
)

#: subcommand -> (module, one-line help). The help is repeated here so that the
#: top-level parser lists every subcommand without importing its module;
#: tests/test_cli_startup.py checks it against each module's own help.
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": (COMMAND_MODULES[0], "simulate one cast and write the rod motion as Parquet"),
    "modes": (COMMAND_MODULES[0], "linear modes of the rod clamped at the handle"),
    "export-motive": (
        COMMAND_MODULES[1],
        "write a simulation as a synthetic Motive CSV export",
    ),
    "inspect": (
        COMMAND_MODULES[2],
        "summarise a Motive CSV export (assets, frames, rate, units, gaps)",
    ),
    "analyze": (
        COMMAND_MODULES[3],
        "analyse one Motive CSV take (RSP, second-order model, peak-to-peak)",
    ),
    "shape": (
        COMMAND_MODULES[4],
        "write a shaped joint trajectory for the robot (from trials or the simulator)",
    ),
    "check-trajectory": (COMMAND_MODULES[4], "check a robot trajectory file"),
    "study": (COMMAND_MODULES[5], "simulation studies of the paper (Table 2, Figs. 6-10)"),
    "make-trial": (
        COMMAND_MODULES[6],
        "simulate one synthetic trial (perturbed rod, noisy markers) as a Motive CSV",
    ),
    "reject": (COMMAND_MODULES[6], "write the result JSON of a trial (or study) that failed"),
    "tables": (
        COMMAND_MODULES[7],
        "peak-to-peak, summary and rejected tables from per-trial analysis JSONs",
    ),
    "report": (COMMAND_MODULES[7], "the summary report: one self-contained HTML file and a PDF"),
    "check-config": (
        COMMAND_MODULES[8],
        "check a config file (keys, types, ranges) without running anything",
    ),
    "analyze-batch": (
        COMMAND_MODULES[9],
        "analyse many Motive CSV takes in one process (one JSON and track per trial)",
    ),
    "export-trajectory": (
        COMMAND_MODULES[10],
        "write a trajectory as the robot controller takes it (CSV or ROS 2 YAML)",
    ),
}
