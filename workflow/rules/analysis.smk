# The takes' analyses, in batches (workflow.analyze_batch; "auto": one job per take up
# to 16 takes, else about 16 jobs): one JSON and one track per take. A take the
# analysis refuses gets a "rejected" record with its reason (the batch goes on), so one
# bad take never stops the run; a machine error (exit 74) fails the job instead.
# A raw take's input is its manifest (results/checksums/takes/), which changes only
# with the take's content: a rerun follows the content, never the file's date. What the
# sheet says of a batch's takes is a parameter (a hash of their rows), so a new sheet
# row reruns only the batch of its take.

for _b, _batch in enumerate(PLAN.analysis_batches()):

    rule:
        name:
            f"analyze_{_b}"
        input:
            takes=PLAN.take_inputs(_batch),
        output:
            json=PLAN.analysis_files(_batch),
            track=PLAN.track_files(_batch),
        log:
            f"logs/analyze/batch_{_b}.log",
        conda:
            "../envs/flycast.yaml"
        params:
            takes=shlex.join(PLAN.take_files(_batch)),
            config=CONFIG_FILE,
            sheet=sheet_flag(),
            rows=PLAN.metadata_hash(_batch),
            cfg_hash=ANALYZE_HASH,
            code=CODE,
        shell:
            "flycast pipeline analyze-batch {params.takes} --config {params.config:q}"
            " {params.sheet} --out-dir results/analysis --track-dir results/tracks"
            " > {log:q} 2>&1"


rule tables:
    input:
        analyses=PLAN.analysis_files(),
        loop=LOOP_FILES,
        sheet=PLAN.sheet_inputs(),
    output:
        peak="results/tables/peak_to_peak.csv",
        summary="results/tables/peak_to_peak_summary.csv",
        rejected="results/tables/rejected.csv",
        plan="results/tables/next_trials.csv",
    log:
        "logs/tables.log",
    conda:
        "../envs/flycast.yaml"
    params:
        config=CONFIG_FILE,
        sheet=sheet_flag(),
        # a function: the reasons quote the plan's names ({cast}_iter{k}_...), which
        # Snakemake would read as wildcards in a plain string
        refused=lambda wildcards: shlex.join(PLAN.refused_args()),
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast pipeline tables --config {params.config:q} --analyses {input.analyses:q}"
        " --loop-files {input.loop:q} {params.sheet} {params.refused}"
        " --peak-to-peak {output.peak:q} --summary {output.summary:q}"
        " --rejected {output.rejected:q} --plan {output.plan:q} > {log:q} 2>&1"
