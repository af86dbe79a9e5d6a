# The run: its configuration resolved and checked once, and its plan. Every input
# function and flag below is a thin wrapper over flycast_analysis.run.RunPlan, which a
# unit test reaches without Snakemake (tests/run/test_plan.py).

import shlex

import snakemake as _smk
from snakemake.exceptions import WorkflowError
from snakemake.logging import logger
from snakemake.utils import validate

from flycast_analysis.config import sections_hash
from flycast_analysis.errors import ConfigError, FlycastError
from flycast_analysis.run import (
    CHECKSUM_DIR,
    REPORT_PUBLISHED,
    RESOLVED_CONFIG,
    TABLES,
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
# `snakemake -n` with one line naming the dotted key. The plan brings the source
# files' manifests (results/checksums/) up to date, even in a dry run: the inputs
# Snakemake compares by date are those, which change only with a file's content.
try:
    CFG = resolve_run_config(
        config, source="merged config (config files, then --config)"
    )
    PLAN = RunPlan(CFG, checksums=CHECKSUM_DIR, write_checksums=True)
except ConfigError as exc:
    raise WorkflowError(f"invalid configuration: {exc}") from None
except OSError as exc:
    raise WorkflowError(f"cannot plan the run: {exc}") from None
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
    logger.warning(f"refused: {_reason}")
STUDIES = PLAN.studies
LOOP_FILES = PLAN.loop_files()


def take_trajectory(wildcards):
    return PLAN.take_trajectory(wildcards.trial)


def step_inputs(wildcards):
    """What the file of an iteration is designed from (RunPlan.step_inputs)."""
    return PLAN.step_inputs(wildcards.cast, int(wildcards.iteration))


def step_hash(wildcards):
    """The config hash the step of an iteration reads (RunPlan.step_hash)."""
    return PLAN.step_hash(int(wildcards.iteration))


def step_flags(wildcards):
    return shlex.join(PLAN.step_args(wildcards.cast, int(wildcards.iteration)))


def sheet_flag():
    return shlex.join(PLAN.sheet_args())


def all_targets():
    return PLAN.targets()


onstart:
    try:
        start_run(CFG, logger)
    except FlycastError as exc:
        raise WorkflowError(str(exc)) from None
