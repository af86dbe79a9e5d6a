# The paper's simulation studies (Table 2, Figs. 6-10): one flycast study run
# each, JSON results plus figures in a folder. A study that fails is recorded
# (status "failed" and the error line of its log) and shown in the report, so
# it never stops the trials' report. Only exit code 1 (a study's own error) is
# recorded: a killed job (137), a machine error (74) or a crash of the
# recorder fails the job, so that a rerun computes the study instead of
# keeping a "failed" that says nothing about it. Switched off by
# workflow.studies: false.


rule study:
    output:
        json="results/studies/{study}.json",
        figures=directory("results/studies/{study}"),
    log:
        "logs/studies/{study}.log",
    wildcard_constraints:
        study=r"(?!sweep$)[a-z0-9][a-z0-9-]*",
    params:
        config=CONFIG_FILE,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study {wildcards.study} --config {params.config:q}"
        " --json {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"
        " || {{ test $? -eq 1 && flycast reject --study {wildcards.study} --log {log:q}"
        " --out {output.json:q} --out-dir {output.figures:q}; }}"


# The gamma_in x beta sweep (Fig. 8) in workflow.sweep_chunks jobs of
# interleaved cells (one core each), so that a scheduler spreads them; a small
# job gathers them into the sweep's JSON, CSV and figure, number for number
# those of a one-job sweep (flycast_analysis.studies_sweep_chunks). A chunk
# that fails is recorded as failed; the gathering then fails and records the
# sweep as failed, which the report shows.
SWEEP_CHUNKS = int(WF["sweep_chunks"])


rule study_sweep_chunk:
    output:
        json="results/studies/sweep_chunks/{chunk}.json",
    log:
        "logs/studies/sweep_chunk_{chunk}.log",
    wildcard_constraints:
        chunk=r"\d+",
    params:
        config=CONFIG_FILE,
        chunks=SWEEP_CHUNKS,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study sweep --config {params.config:q} --workers 1"
        " --chunk {wildcards.chunk} --chunks {params.chunks}"
        " --json {output.json:q} > {log:q} 2>&1"
        " || {{ test $? -eq 1 && flycast reject --study sweep --log {log:q}"
        " --out {output.json:q}; }}"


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
    params:
        config=CONFIG_FILE,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast study sweep --config {params.config:q} --gather {input.parts:q}"
        " --json {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"
        " || {{ test $? -eq 1 && flycast reject --study sweep --log {log:q}"
        " --out {output.json:q} --out-dir {output.figures:q}; }}"
