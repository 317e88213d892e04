# Tables 3-5, the figures and figures/REPORT.md from the evaluations and runs; `snakemake --report` shows
# the outputs marked report() with the captions of workflow/report/.


rule table:
    """Table 3, 4 or 5 (figures/table{n}.csv and .md) from its evaluations (common.smk: TABLES)."""
    wildcard_constraints:
        n="|".join(TABLES),
    input:
        table_inputs,
    output:
        report(
            "figures/table{n}.csv", caption="../report/table.rst", category="Tables", labels={"table": "{n}"}
        ),
        "figures/table{n}.md",
    log:
        "logs/report/table{n}.log",
    benchmark:
        "benchmarks/report/table{n}.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report table{wildcards.n} {input} --out figures/table{wildcards.n} > {log} 2>&1"


rule figure:
    """A figure drawn from runs or tables (common.smk: FIGURES): the reward curves of Figures 5 and 6,
    the success rates of Table 4, the noise sweep of Table 5."""
    wildcard_constraints:
        figure="|".join(FIGURES),
    input:
        figure_inputs,
    output:
        report(
            "figures/{figure}.png",
            caption="../report/figure.rst",
            category="Figures",
            labels={"figure": "{figure}"},
        ),
        "figures/{figure}.pdf",
    params:
        command=figure_command,
    log:
        "logs/report/{figure}.log",
    benchmark:
        "benchmarks/report/{figure}.tsv"
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "python -m paper_repro report {params.command} {input} --out figures/{wildcards.figure} > {log} 2>&1"


rule fig7_sample_paths:
    """The same evaluation episodes of each method of Figure 7 (config workflow.fig7_experiments: the
    paper's region growing + reuse and the chosen remedy), a row each, and the rerun recordings of their
    recorded episodes (common.smk: recorded_episodes), from one re-simulation of each evaluation."""
    input:
        models=fig7_models(),
    output:
        report(
            "figures/fig7_sample_paths.png",
            caption="../report/fig7.rst",
            category="Figures",
            labels={"figure": "fig7_sample_paths"},
        ),
        "figures/fig7_sample_paths.pdf",
        recordings=fig7_recordings(),
    params:
        episodes=episode_list(FIG7_EPISODES),
        recorded=episode_list(recorded_episodes(FIG7_EXPERIMENTS[0])),  # the same for each
    log:
        "logs/report/fig7.log",
    benchmark:
        "benchmarks/report/fig7.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro report fig7 --run {input.models} --episodes {params.episodes} "
        "--threads {threads} --total {EVAL_EPISODES} --out figures/fig7_sample_paths "
        "--record-dir data/recordings --record {params.recorded} > {log} 2>&1"


rule report:
    """figures/REPORT.md: every table and figure beside the paper's numbers, seeds, rule wall times."""
    input:
        tables=expand("figures/table{n}.md", n=TABLES),
        figures=expand("figures/{name}.png", name=[*FIGURES, "fig7_sample_paths"]),
        recordings=recordings(),
        runs=run_models(TABLE3 + TABLE4),
        single_on_heavy=q_single_evals(SINGLE_ON_HEAVY),
    output:
        report("figures/REPORT.md", caption="../report/report_md.rst", category="Report"),
    params:
        config=CONFIG_FILE,
        source=SOURCE,
    log:
        "logs/report/report.log",
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report markdown {input.tables} {input.figures} {input.recordings} {input.runs} "
        "{input.single_on_heavy} "
        "--config {params.config} --source {params.source} --benchmarks benchmarks --out {output} > {log} 2>&1"
