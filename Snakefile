# flycast-analysis: Motive takes of a fly-casting rod -> rod-tip analysis ->
# shaped wrist trajectories -> before/after report. Run: snakemake --cores 2
# Every rule is one `flycast <step>` call with a log; all logic is in the package.

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

from flycast_analysis.config import check_document_size
from flycast_analysis.errors import ConfigError

min_version("9.25")


configfile: "config/config.yaml"


# An alias bomb in a config file loads small (PyYAML shares aliased nodes) but
# explodes in any walk over it (the schema check, a hash): bound it first.
try:
    check_document_size(config, "merged config (config files, then --config)")
except ConfigError as exc:
    raise WorkflowError(f"invalid configuration: {exc}") from None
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
