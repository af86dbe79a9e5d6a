# The paper's simulation studies (Table 2, Figs. 6-10): one flycast study run
# each, JSON results plus figures in a folder. A study that fails is recorded
# (status "failed" and the error line of its log) and shown in the report, so
# it never stops the trials' report. Switched off by workflow.studies: false.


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
        cfg_hash=CONFIG_HASH,
        code=PKG_FINGERPRINT,
    shell:
        "flycast study {wildcards.study} --config {params.config:q}"
        " --json {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"
        " || flycast reject --study {wildcards.study} --log {log:q}"
        " --out {output.json:q} --out-dir {output.figures:q}"


# The gamma_in x beta sweep (Fig. 8) runs its cases in worker processes: it
# gets the threads, so it never shares the cores with another job.
rule study_sweep:
    output:
        json="results/studies/sweep.json",
        figures=directory("results/studies/sweep"),
    log:
        "logs/studies/sweep.log",
    threads: 2
    params:
        config=CONFIG_FILE,
        cfg_hash=CONFIG_HASH,
        code=PKG_FINGERPRINT,
    shell:
        "flycast study sweep --config {params.config:q} --workers {threads}"
        " --json {output.json:q} --out-dir {output.figures:q} > {log:q} 2>&1"
        " || flycast reject --study sweep --log {log:q}"
        " --out {output.json:q} --out-dir {output.figures:q}"
