"""Subcommands of the ``flycast`` command, one module per area.

Each module defines ``register(subparsers)``, which adds its subparsers and
sets ``func`` (a callable ``args -> int``) on each. :mod:`flycast_analysis.cli`
imports the modules listed in ``COMMAND_MODULES``.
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
)
