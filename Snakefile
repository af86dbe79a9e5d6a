# flycast-analysis: Motive takes of a fly-casting rod -> rod-tip analysis ->
# shaped wrist trajectories -> before/after report. Run: snakemake --cores 2
# Every rule is one `flycast <step>` call with a log; all logic is in the package.

from snakemake.utils import min_version, validate

min_version("9.25")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/synthetic.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/shaping.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        all_targets(),
