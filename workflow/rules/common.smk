# The run: its configuration resolved and checked once, and its plan. Every input
# function below is a thin wrapper over flycast_analysis.run.RunPlan, which a unit
# test reaches without Snakemake.

import os
import shlex

import snakemake as _smk
from snakemake.exceptions import WorkflowError
from snakemake.logging import logger
from snakemake.utils import validate

from flycast_analysis.config import sections_hash
from flycast_analysis.errors import ConfigError, FlycastError
from flycast_analysis.iteration import trial_seed
from flycast_analysis.run import (
    RESOLVED_CONFIG,
    RunPlan,
    package_fingerprint,
    resolve_run_config,
    start_run,
)


wildcard_constraints:
    trial=r"[A-Za-z0-9_-]+",
    cast=r"[A-Za-z0-9-]+",
    iteration=r"\d+",
    study=r"[a-z0-9][a-z0-9-]*",


# Snakemake's config (config/config.yaml, each --configfile, then --config) over the
# package defaults, checked once (keys, types, ranges): a bad value stops even
# `snakemake -n` with one line naming the dotted key.
try:
    CFG = resolve_run_config(config, source="merged config (config files, then --config)")
    PLAN = RunPlan(CFG)
except ConfigError as exc:
    raise WorkflowError(f"invalid configuration: {exc}") from None
validate(CFG, "../schemas/config.schema.yaml")
WF = CFG["workflow"]
SYN = WF["synthetic"]
CONFIG_FILE = RESOLVED_CONFIG
# Reruns: a rule carries the hash of the sections its step reads, and the package's
# fingerprint (Snakemake's code trigger covers the shell text only).
CODE = package_fingerprint()
ALL_HASH = sections_hash(CFG)
TAKE_HASH = sections_hash(CFG, ("rod", "arm", "casts", "simulation", "export"))
ANALYZE_HASH = sections_hash(CFG, ("tracks", "analysis", "rod"))
for _entry, _reason in PLAN.refused:
    logger.warning(f"not a take: {_reason}")


def take_file(wildcards):
    """The take's file: in the raw folder, or the synthetic one."""
    return PLAN.take_file(wildcards.trial)


def synthetic_take_flags(takes):
    """`--take NAME FILE SEED` per synthetic take (a param: a change reruns the group)."""
    seed = SYN["seed"]
    return shlex.join(
        [w for t in takes for w in ("--take", t, PLAN.take_trajectory(t), str(trial_seed(seed, t)))]
    )


def step_inputs(wildcards):
    """What the file of an iteration is designed from (RunPlan.step_inputs)."""
    return PLAN.step_inputs(wildcards.cast, int(wildcards.iteration))


def step_flags(wildcards):
    ins = step_inputs(wildcards)
    flags = ["--takes", *ins["analyses"], "--tracks", *ins["tracks"]]
    flags += ["--history", *ins["history"]]
    loop = PLAN.casts.get(wildcards.cast)
    if int(wildcards.iteration) == 0 and loop is not None and loop.base:
        flags += ["--trajectory", loop.base]
    return shlex.join(flags)


def probe_outputs():
    """The probe files (and sidecars) of an iteration, for an update with probes."""
    stem = "results/trajectories/{cast}_iter{iteration}_"
    return [f"{stem}{p}.{ext}" for p in PLAN.probes for ext in ("csv", "json")]


def analyses(trials=None):
    return [f"results/analysis/{t}.json" for t in (PLAN.trials if trials is None else trials)]


def tracks(trials=None):
    return [f"results/tracks/{t}.parquet" for t in (PLAN.trials if trials is None else trials)]


def sheet_flag():
    return shlex.join(["--sheet", PLAN.sheet_file]) if os.path.isfile(PLAN.sheet_file) else ""


def sheet_input():
    return [PLAN.sheet_file] if os.path.isfile(PLAN.sheet_file) else []


def refused_flags():
    """`--refused ENTRY REASON` per raw entry the plan refuses (a param: a change reruns tables)."""
    return shlex.join([a for e, r in PLAN.refused for a in ("--refused", e, r)])


STUDIES = list(WF["study_names"]) if WF["studies"] else []
LOOP_FILES = PLAN.targets()
TABLES = [
    "results/tables/peak_to_peak.csv",
    "results/tables/peak_to_peak_summary.csv",
    "results/tables/rejected.csv",
    "results/tables/next_trials.csv",
]


def all_targets():
    return [
        *TABLES,
        *LOOP_FILES,
        *[f"results/studies/{s}.json" for s in STUDIES],
        "reports/summary.html",
        "reports/summary.pdf",
    ]


onstart:
    try:
        start_run(CFG, logger)
    except FlycastError as exc:
        raise WorkflowError(str(exc)) from None
