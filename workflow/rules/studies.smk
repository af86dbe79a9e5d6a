# The simulation studies (Table 2, Figs. 6-10, robustness, budget): one flycast study
# run each, JSON results plus figures in a folder. A study that cannot run (its own
# data or config error) records itself as failed (--record-failure) and the report
# shows it, so it never stops the takes' report; a killed job or a machine error
# (exit 74) fails the job, so that a rerun computes the study.


rule study:
    output:
        json="results/studies/{study}.json",
        figures=directory("results/studies/{study}"),
    log:
        "logs/studies/{study}.log",
    wildcard_constraints:
        study=r"(?!sweep$)[a-z0-9][a-z0-9-]*",
    conda:
        "../envs/flycast.yaml"
    params:
        config=CONFIG_FILE,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study {wildcards.study} --config {params.config:q} --record-failure --quiet"
        " -o {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"


# The gamma_in x beta sweep (Fig. 8) in workflow.sweep_chunks jobs of interleaved cells
# (one core each), so that a scheduler spreads them; a small job gathers them into the
# sweep's JSON, CSV and figure, number for number those of a one-job sweep.
SWEEP_CHUNKS = int(WF["sweep_chunks"])


rule study_sweep_chunk:
    output:
        json="results/studies/sweep_chunks/{chunk}.json",
    log:
        "logs/studies/sweep_chunk_{chunk}.log",
    wildcard_constraints:
        chunk=r"\d+",
    conda:
        "../envs/flycast.yaml"
    params:
        config=CONFIG_FILE,
        chunks=SWEEP_CHUNKS,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study sweep --config {params.config:q} --workers 1 --record-failure --quiet"
        " --chunk {wildcards.chunk} --chunks {params.chunks}"
        " -o {output.json:q} > {log:q} 2>&1"


rule study_sweep:
    input:
        parts=expand(
            "results/studies/sweep_chunks/{chunk}.json", chunk=range(SWEEP_CHUNKS)
        ),
    output:
        json="results/studies/sweep.json",
        figures=directory("results/studies/sweep"),
    log:
        "logs/studies/sweep.log",
    conda:
        "../envs/flycast.yaml"
    params:
        config=CONFIG_FILE,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study sweep --config {params.config:q} --gather {input.parts:q} --record-failure"
        " --quiet -o {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"
