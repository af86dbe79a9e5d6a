# The summary report: one self-contained HTML file and a PDF with the same content,
# and every figure of it as a PNG; all are in `snakemake --report`, with the captions
# of workflow/report/*.rst. Built in results/report/ (Snakemake deletes a job's outputs
# when it starts), then published to reports/ by the same job, each part replaced whole:
# a run killed meanwhile leaves the last complete report in reports/.


report: "../report/workflow.rst"


rule report:
    input:
        analyses=PLAN.analysis_files(),
        tracks=PLAN.track_files(),
        loop=LOOP_FILES,
        studies=[f"results/studies/{s}.json" for s in STUDIES],
        takes=PLAN.take_inputs(),
        sheet=PLAN.sheet_inputs(),
        tables=list(TABLES),
    output:
        html=report(
            "results/report/summary.html",
            caption="../report/summary.rst",
            category="Summary",
            labels={"report": "HTML"},
        ),
        pdf=report(
            "results/report/summary.pdf",
            caption="../report/summary.rst",
            category="Summary",
            labels={"report": "PDF"},
        ),
        figures=report(
            directory("results/report/figures"),
            patterns=["{figure}.png"],
            caption="../report/figure.rst",
            category="Figures",
            labels={"figure": "{figure}"},
        ),
    log:
        "logs/report.log",
    conda:
        "../envs/flycast.yaml"
    params:
        inputs=shlex.join(PLAN.take_files()),
        published=REPORT_PUBLISHED,
        config=CONFIG_FILE,
        sheet=sheet_flag(),
        studies=shlex.join(STUDIES),
        smk=_smk.__version__,
        cfg_hash=ALL_HASH,
        code=CODE,
    shell:
        "flycast pipeline report --config {params.config:q} {params.sheet}"
        " --analyses {input.analyses:q} --tracks {input.tracks:q}"
        " --trajectories {input.loop:q} --studies-dir results/studies"
        " --studies {params.studies} --inputs {params.inputs}"
        " --peak-to-peak {input.tables[0]:q} --summary {input.tables[1]:q}"
        " --rejected {input.tables[2]:q} --plan {input.tables[3]:q}"
        " --snakemake-version {params.smk}"
        " --html {output.html:q} --pdf {output.pdf:q}"
        " --figures-dir {output.figures:q} > {log:q} 2>&1"
        " && flycast pipeline publish-report --html {output.html:q} --pdf {output.pdf:q}"
        " --figures-dir {output.figures:q} --to {params.published:q} >> {log:q} 2>&1"
