# One analysis per trial. A trial flycast analyze refuses is recorded by
# flycast reject (status "rejected" and the error line of the log), so one bad
# take never stops the run; the tables and the report list it. Only exit code 1
# (a refused input) is a rejection: a machine error (74: disk full, I/O error)
# or a kill fails the job, which the next run reruns.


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
