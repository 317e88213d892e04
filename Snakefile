# The reproduction workflow: every training run, evaluation and sweep into Tables 3-5, Figures 5-7,
# rerun recordings and figures/REPORT.md. The rules live in workflow/rules/, their helpers in
# workflow/rules/common.smk, the settings in config/ (config/README.md).
#   snakemake --cores 2                                   paper scale (config/extensions.yaml), from scratch
#   snakemake --cores 2 --configfile config/smoke.yaml    the reduced smoke configuration (CI)
#   snakemake --cores 2 --config source=reference         rebuild from the committed data/reference runs
#   snakemake --cores 2 screening                          every screen (config screening), or screen_NAME
#   snakemake --cores 2 many_robots                        three and four robots (config many_robots)
#   snakemake --report report.html                        after a run: Snakemake's browsable report of it

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/extensions.yaml"


report: "workflow/report/workflow.rst"  # snakemake --report report.html: tables, figures, REPORT.md


include: "workflow/rules/common.smk"


rule all:
    input:
        "figures/REPORT.md",
        analyses(),  # the failures' anatomy of every evaluated network, and the two-robot ones' cooperation


include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/record.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/screening.smk"
include: "workflow/rules/many_robots.smk"
