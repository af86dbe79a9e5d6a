# Helpers: which trials exist, where each comes from, and the per-trial flags.
# Parsing and validation live in the package (flycast_analysis.report.read_trials_sheet);
# this file only maps them to paths.

import hashlib
import os
import shlex
from importlib import resources
from pathlib import Path

import snakemake as _smk
from snakemake.exceptions import WorkflowError
from snakemake.logging import logger

from flycast_analysis import __version__ as FLYCAST_VERSION
from flycast_analysis.config import (
    RESOLVED_CONFIG,
    resolve_run_config,
    sections_hash,
    write_resolved_config,
)
from flycast_analysis.errors import ConfigError
from flycast_analysis.io import RunLockedError, acquire_run_lock
from flycast_analysis.report import (
    check_trajectories,
    read_trials_sheet,
    scan_raw_dir,
    trial_metadata,
)
from flycast_analysis.studies import trial_seed


wildcard_constraints:
    trial=r"[A-Za-z0-9_-]+",
    cast=r"[A-Za-z0-9-]+",
    condition=r"before|after",
    k=r"\d+",
    iteration=r"\d+",
    study=r"[a-z0-9][a-z0-9-]*",


WF = config["workflow"]
SYN = WF["synthetic"]

# The configuration of the run: Snakemake's `config` (config/config.yaml, each
# --configfile in order, then the --config overrides) over the package
# defaults, checked once now (keys, types, then every range), so a bad value
# stops the run before any job with a one-line error naming the dotted key.
# The onstart handler writes it to CONFIG_FILE, which every flycast step reads.
try:
    PKG_CONFIG = resolve_run_config(
        config, source="merged config (config files, then --config)"
    )
except ConfigError as exc:
    raise WorkflowError(f"invalid configuration: {exc}") from None
CONFIG_FILE = RESOLVED_CONFIG
# Reruns: a change of a package section reruns the steps that read it (each
# rule's cfg_hash covers the sections its step reads; CONFIG_HASH all of them);
# a change of the package's code reruns every step (SNAKEMAKE_NOTES section 7).
CONFIG_HASH = sections_hash(PKG_CONFIG)
# make-trial: the rod, arm, cast, simulation and export sections (and the
# joint limits of a commanded trajectory); analyze: tracks and analysis.
MAKE_TRIAL_CONFIG_HASH = sections_hash(
    PKG_CONFIG, ("rod", "arm", "casts", "simulation", "export", "limits")
)
ANALYZE_CONFIG_HASH = sections_hash(PKG_CONFIG, ("tracks", "analysis"))


def _package_fingerprint():
    """A hash of the package's source files (Python, YAML, templates)."""
    root = Path(str(resources.files("flycast_analysis")))
    h = hashlib.sha256(FLYCAST_VERSION.encode())
    for path in sorted(root.rglob("*")):
        if path.suffix in (".py", ".yaml", ".j2") and "__pycache__" not in path.parts:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


PKG_FINGERPRINT = _package_fingerprint()
SNAKEMAKE_VERSION = _smk.__version__

# The raw folder's *.csv entries: trials, and the entries that are not takes
# (a bad name, a dangling link, a link to a non-CSV file, a directory), which
# are listed in rejected.csv and the report with the reason, rather than
# skipped silently or left to fail a step (flycast_analysis.raw_inputs).
RAW_SCAN = scan_raw_dir(WF["raw_dir"])
RAW_TRIALS = RAW_SCAN.trials
for _entry, _reason in RAW_SCAN.refused:
    logger.warning(f"not a trial: {_reason}")
# Synthetic trials only for an empty raw folder: one with refused entries only
# gives tables listing them, never silently the simulator's takes.
USE_SYNTHETIC = not RAW_TRIALS and not RAW_SCAN.refused and SYN["enabled_when_no_raw"]
SYN_CONDITIONS = ["before", "after"] if WF["shaping"] else ["before"]
SYNTHETIC_TRIALS = [
    f"{cast}_{condition}_{k}"
    for cast in SYN["casts"]
    for condition in SYN_CONDITIONS
    for k in range(1, SYN["trials_per_condition"] + 1)
]
TRIALS = RAW_TRIALS if RAW_TRIALS else (SYNTHETIC_TRIALS if USE_SYNTHETIC else [])

SHEET_FILE = WF["trials_sheet"]
try:
    SHEET = read_trials_sheet(SHEET_FILE)
except ConfigError as exc:
    raise WorkflowError(f"invalid trials sheet: {exc}") from None
META = {t: trial_metadata(t, SHEET) for t in TRIALS}
try:
    check_trajectories(META, SHEET_FILE)
except ConfigError as exc:
    raise WorkflowError(f"invalid trials sheet: {exc}") from None
if RAW_TRIALS and sorted(set(SHEET) - set(RAW_TRIALS)):
    logger.warning(
        f"{SHEET_FILE} lists trials with no file in {WF['raw_dir']}: "
        f"{', '.join(sorted(set(SHEET) - set(RAW_TRIALS)))}"
    )


def _trial_csv(trial):
    if trial in RAW_TRIALS:
        return os.path.join(WF["raw_dir"], f"{trial}.csv")
    return f"results/synthetic/{trial}.csv"


def trial_csv(wildcards):
    """The take of a trial: {raw_dir}/{trial}.csv, or the synthetic one."""
    return _trial_csv(wildcards.trial)


def input_csvs():
    return [_trial_csv(t) for t in TRIALS]


def analyze_flags(wildcards):
    """Per-trial marker names from the sheet (else the package defaults)."""
    meta = META[wildcards.trial]
    flags = []
    if meta.tip_marker:
        flags += ["--tip-marker", meta.tip_marker]
    if meta.handle_markers:
        flags += ["--handle-markers", ",".join(meta.handle_markers)]
    return shlex.join(flags)


# ---- synthetic trials -------------------------------------------------------


def synthetic_trajectory(wildcards):
    """An 'after' trial commands the trajectory shaped from the 'before' trials."""
    if wildcards.condition == "after":
        return [f"results/trajectories/{wildcards.cast}_iter1.csv"]
    return []


def synthetic_flags(wildcards):
    seed = trial_seed(
        SYN["seed"], wildcards.cast, wildcards.condition, int(wildcards.k)
    )
    flags = ["--seed", str(seed)]
    for path in synthetic_trajectory(wildcards):
        flags += ["--trajectory", path]
    return shlex.join(flags)


# ---- shaping ----------------------------------------------------------------


def _before_trials(cast):
    return [t for t in TRIALS if META[t].cast == cast and META[t].condition == "before"]


def shaped_trajectories():
    """results/trajectories/{cast}_iter{k}.csv per cast with 'before' trials (k = 1 + their iteration)."""
    if not WF["shaping"]:
        return []
    out = []
    for cast in sorted({META[t].cast for t in TRIALS}):
        before = _before_trials(cast)
        if cast in PKG_CONFIG["casts"] and before:
            k = 1 + max(META[t].iteration for t in before)
            out.append(f"results/trajectories/{cast}_iter{k}.csv")
    return out


def _shape_trials(wildcards):
    k = int(wildcards.iteration) - 1
    return [t for t in _before_trials(wildcards.cast) if META[t].iteration == k]


def shape_analyses(wildcards):
    return [f"results/analysis/{t}.json" for t in _shape_trials(wildcards)]


def shape_trial_flags(wildcards):
    return shlex.join(
        [a for path in shape_analyses(wildcards) for a in ("--trial", path)]
    )


def shape_base(wildcards):
    """The trajectory the 'before' trials commanded, if the sheet names one."""
    given = sorted(
        {META[t].trajectory for t in _shape_trials(wildcards) if META[t].trajectory}
    )
    return given[:1]


def shape_flags(wildcards):
    flags = []
    for path in shape_base(wildcards):
        flags += ["--trajectory", path]
    return shlex.join(flags)


# ---- studies and report -----------------------------------------------------


STUDIES = list(WF["study_names"]) if WF["studies"] else []


def study_jsons():
    return [f"results/studies/{s}.json" for s in STUDIES]


def sheet_input():
    return [SHEET_FILE] if os.path.isfile(SHEET_FILE) else []


def refused_flags():
    """`--refused ENTRY REASON` per raw entry that is not a take (a params: a change reruns tables)."""
    return shlex.join([a for e, r in RAW_SCAN.refused for a in ("--refused", e, r)])


def sheet_flag():
    return shlex.join(["--sheet", SHEET_FILE]) if os.path.isfile(SHEET_FILE) else ""


TABLES = [
    "results/tables/peak_to_peak.csv",
    "results/tables/peak_to_peak_summary.csv",
    "results/tables/rejected.csv",
]


def all_targets():
    return [
        *TABLES,
        *shaped_trajectories(),
        *study_jsons(),
        "reports/summary.html",
        "reports/summary.pdf",
    ]


# ---- one run at a time; restart after a kill ---------------------------------


def take_run_lock():
    """Refuse to start while another run of this folder is alive (flycast_analysis.run_lock).

    The profile turns Snakemake's lock off (nolock: a killed run would leave it
    stale); this lock is released by the kernel when the holder exits, so a
    killed run never blocks the next one. Taken before any job or clean-up.
    """
    try:
        acquire_run_lock()
    except RunLockedError as exc:
        raise WorkflowError(str(exc)) from None


def remove_stale_temporaries():
    """Delete the `.NAME.*.tmp` files a killed step left beside its outputs.

    flycast writes every output to such a temporary file and renames it
    (flycast_analysis.io.atomic_path), so a SIGKILL can leave one behind; no step
    reads them, and the rerun (rerun-incomplete) writes the outputs anew.
    Safe because a run owns these folders (the run lock: one run at a time).
    """
    stale = [
        p
        for top in ("results", "reports")
        if os.path.isdir(top)
        for p in Path(top).rglob(".*.tmp")
        if p.is_file()
    ]
    for p in stale:
        p.unlink(missing_ok=True)
    if stale:
        logger.info(
            f"removed {len(stale)} temporary file(s) left by an interrupted run"
        )


onstart:
    take_run_lock()
    remove_stale_temporaries()
    if write_resolved_config(PKG_CONFIG, CONFIG_FILE):
        logger.info(f"wrote the resolved configuration to {CONFIG_FILE}")
