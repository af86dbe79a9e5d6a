# The summary report: one self-contained HTML file and a PDF with the same
# content, and every figure of it as a PNG; all are in `snakemake --report`,
# with the captions of workflow/report/*.rst.


report: "../report/workflow.rst"


rule report:
    input:
        analyses=expand("results/analysis/{trial}.json", trial=TRIALS),
        tracks=expand("results/tracks/{trial}.parquet", trial=TRIALS),
        trajectories=shaped_trajectories(),
        studies=study_jsons(),
        csvs=input_csvs(),
        sheet=sheet_input(),
        peak="results/tables/peak_to_peak.csv",
        summary="results/tables/peak_to_peak_summary.csv",
        rejected="results/tables/rejected.csv",
    output:
        html=report(
            "reports/summary.html",
            caption="../report/summary.rst",
            category="Summary",
            labels={"report": "HTML"},
        ),
        pdf=report(
            "reports/summary.pdf",
            caption="../report/summary.rst",
            category="Summary",
            labels={"report": "PDF"},
        ),
        figures=report(
            directory("reports/figures"),
            patterns=["{figure}.png"],
            caption="../report/figure.rst",
            category="Figures",
            labels={"figure": "{figure}"},
        ),
    log:
        "logs/report.log",
    params:
        config=CONFIG_FILE,
        cfg_hash=CONFIG_HASH,
        sheet=sheet_flag(),
        studies=shlex.join(STUDIES),
        smk=SNAKEMAKE_VERSION,
        code=PKG_FINGERPRINT,
    shell:
        "flycast report --config {params.config:q} {params.sheet}"
        " --analyses {input.analyses:q} --tracks {input.tracks:q}"
        " --trajectories {input.trajectories:q} --studies-dir results/studies"
        " --studies {params.studies} --inputs {input.csvs:q}"
        " --peak-to-peak {input.peak:q} --summary {input.summary:q}"
        " --rejected {input.rejected:q} --snakemake-version {params.smk}"
        " --html {output.html:q} --pdf {output.pdf:q}"
        " --figures-dir {output.figures:q} > {log:q} 2>&1"
