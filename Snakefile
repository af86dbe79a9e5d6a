# flycast-analysis: takes of a fly-casting rod -> rod-tip tracks -> RSP, omega_n, zeta ->
# the loop's next robot file and the takes to record next -> the report.
# Run: snakemake --cores 2. Every rule is one `flycast <step>` call with a log; the
# logic is in the package (flycast_analysis.run.RunPlan answers every input function).

from snakemake.utils import min_version

min_version("9.25")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/synthetic.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/loop.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        all_targets(),
