"""Subcommands of the ``flycast`` command, one module per area.

Each module defines ``register(subparsers)``, which adds its subparsers and
sets ``func`` (a callable ``args -> int``) on each. :mod:`flycast_analysis.cli`
imports only the module of the subcommand being run (:data:`COMMANDS` maps each
user command to its module and its one-line help, :data:`PIPELINE` each of the
workflow's own steps, listed under ``flycast pipeline``), so that ``flycast
--help`` and ``flycast analyze`` do not pay for scipy.signal, matplotlib or numba
at start.
"""

#: module -> the group its subcommands belong to ("user" or "pipeline").
COMMAND_MODULES: dict[str, str] = {
    "flycast_analysis.commands.analyze": "user",  # analyze
    "flycast_analysis.commands.shape": "user",  # shape, check-trajectory
    "flycast_analysis.commands.export_trajectory": "user",  # export-trajectory
    "flycast_analysis.commands.study": "user",  # study iterations|sweep|...
    "flycast_analysis.commands.motive": "user",  # inspect
    "flycast_analysis.commands.sim": "user",  # simulate, modes
    "flycast_analysis.commands.export": "user",  # export-motive
    "flycast_analysis.commands.config": "user",  # check-config
    "flycast_analysis.commands.analyze_batch": "pipeline",  # analyze-batch
    "flycast_analysis.commands.synthetic": "pipeline",  # make-takes
    "flycast_analysis.commands.report": "pipeline",  # tables, report
    "flycast_analysis.commands.publish": "pipeline",  # publish-report
}

_M = "flycast_analysis.commands."

#: User command -> (module, one-line help). The help is repeated here so that the
#: top-level parser lists every subcommand without importing its module;
#: tests/commands/test_startup.py checks it against each module's own help.
COMMANDS: dict[str, tuple[str, str]] = {
    "analyze": (_M + "analyze", "analyse one take (RSP, second-order model, peak-to-peak)"),
    "shape": (
        _M + "shape",
        "write the loop's next robot file (from the takes, or on the simulator)",
    ),
    "check-trajectory": (_M + "shape", "check a robot trajectory file against the limits"),
    "export-trajectory": (
        _M + "export_trajectory",
        "write a trajectory as the robot controller takes it (CSV or ROS 2 YAML)",
    ),
    "study": (_M + "study", "simulation studies (Table 2, Figs. 6-10, robustness, budget)"),
    "inspect": (_M + "motive", "summarise a Motive CSV export (assets, frames, rate, units, gaps)"),
    "simulate": (_M + "sim", "simulate one cast and write the rod motion as Parquet"),
    "modes": (_M + "sim", "linear modes of the rod clamped at the handle"),
    "export-motive": (_M + "export", "write a simulation as a synthetic Motive CSV export"),
    "check-config": (
        _M + "config",
        "check a config file (keys, types, ranges) without running anything",
    ),
}

#: The workflow's own steps (``flycast pipeline STEP``) -> (module, one-line help).
PIPELINE: dict[str, tuple[str, str]] = {
    "analyze-batch": (
        _M + "analyze_batch",
        "analyse many takes in one process (one JSON and track per take)",
    ),
    "make-takes": (
        _M + "synthetic",
        "simulate synthetic takes (perturbed rod, noisy markers) as Motive CSVs",
    ),
    "tables": (_M + "report", "the result tables and the plan of the next takes"),
    "report": (_M + "report", "the summary report: one self-contained HTML file and a PDF"),
    "publish-report": (
        _M + "publish",
        "copy a built report to reports/, each part replaced whole",
    ),
}
