# One analysis per trial. A trial flycast analyze refuses is recorded by
# flycast reject (status "rejected" and the error line of the log), so one bad
# take never stops the run; the tables and the report list it. Only exit code 1
# (a refused input) is a rejection: a machine error (74: disk full, I/O error)
# or a kill fails the job, which the next run reruns.

from argparse import Namespace

# workflow.analyze_batch > 1: the trials are analysed that many per job by
# flycast analyze-batch (one process: the ~0.3-0.6 s start of a flycast analyze is
# paid once per batch, not per trial), with the same per-trial results, rejected
# records included. A batch holds trials of one kind (raw, or synthetic of one
# condition and iteration: an "after" take needs the shaping of the "before"
# analyses), in name order; adding a trial reruns its batch only if the names
# after it are unchanged. "auto" (config/config.yaml) keeps one job per trial
# up to AUTO_BATCH_JOBS trials (a dropped take reruns nothing else) and beyond
# that makes batches of ceil(trials / AUTO_BATCH_JOBS): a few hundred takes
# then pay a few dozen process starts, not one each (issue 14: 1.05 s per
# trial at 100 takes with one job each, 0.13 s in batches of 25).
AUTO_BATCH_JOBS = 16


def analyze_batch_size(setting, n_trials):
    """workflow.analyze_batch as a batch size: an integer >= 1, or "auto"."""
    if setting == "auto":
        return max(1, -(-n_trials // AUTO_BATCH_JOBS))
    return int(setting)


ANALYZE_BATCH = analyze_batch_size(WF["analyze_batch"], len(TRIALS))


def analysis_batches(size):
    """The trials in batches of at most `size`, each of one kind (see above)."""
    kinds = {}
    for t in TRIALS:
        key = (t in RAW_TRIALS, META[t].condition, META[t].iteration)
        kinds.setdefault(key, []).append(t)
    return [
        trials[i : i + size]
        for key in sorted(kinds)
        for trials in [sorted(kinds[key])]
        for i in range(0, len(trials), size)
    ]


def batch_marker_flags(trials):
    """The batch's per-trial marker names (a param: a changed row reruns its batch)."""
    return shlex.join([f"{t}:{analyze_flags(Namespace(trial=t))}" for t in trials])


if ANALYZE_BATCH == 1:

    rule analyze:
        input:
            csv=trial_csv,
        output:
            json="results/analysis/{trial}.json",
            track="results/tracks/{trial}.parquet",
        log:
            "logs/analyze/{trial}.log",
        params:
            config=CONFIG_FILE,
            flags=analyze_flags,
            cfg_hash=ANALYZE_CONFIG_HASH,
            code=PKG_FINGERPRINT,
        shell:
            "flycast analyze {input.csv:q} --config {params.config:q}"
            " --trial {wildcards.trial} {params.flags}"
            " --track-out {output.track:q} --json {output.json:q} > {log:q} 2>&1"
            " || {{ test $? -eq 1 && flycast reject --trial {wildcards.trial} --log {log:q}"
            " --out {output.json:q} --track-out {output.track:q}; }}"

else:
    for _b, _trials in enumerate(analysis_batches(ANALYZE_BATCH)):

        rule:
            name:
                f"analyze_batch_{_b}"
            input:
                csvs=[_trial_csv(t) for t in _trials],
            output:
                json=[f"results/analysis/{t}.json" for t in _trials],
                track=[f"results/tracks/{t}.parquet" for t in _trials],
            log:
                f"logs/analyze/batch_{_b}.log",
            params:
                config=CONFIG_FILE,
                sheet=sheet_flag(),
                markers=batch_marker_flags(_trials),
                cfg_hash=ANALYZE_CONFIG_HASH,
                code=PKG_FINGERPRINT,
            shell:
                "flycast analyze-batch {input.csvs:q} --config {params.config:q}"
                " {params.sheet} --out-dir results/analysis --track-dir results/tracks"
                " > {log:q} 2>&1"


rule tables:
    input:
        analyses=expand("results/analysis/{trial}.json", trial=TRIALS),
        sheet=sheet_input(),
    output:
        peak="results/tables/peak_to_peak.csv",
        summary="results/tables/peak_to_peak_summary.csv",
        rejected="results/tables/rejected.csv",
    log:
        "logs/tables.log",
    params:
        sheet=sheet_flag(),
        refused=refused_flags(),
        code=PKG_FINGERPRINT,
    shell:
        "flycast tables --analyses {input.analyses:q} {params.sheet} {params.refused}"
        " --peak-to-peak {output.peak:q} --summary {output.summary:q}"
        " --rejected {output.rejected:q} > {log:q} 2>&1"
