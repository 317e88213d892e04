# The reproduction workflow: every training run, evaluation and sweep into Tables 3-5, Figures 5-7,
# rerun recordings and figures/REPORT.md.
#   snakemake --cores 2                                   paper scale (config/paper.yaml), from scratch
#   snakemake --cores 2 --configfile config/smoke.yaml    the reduced smoke configuration (CI)
#   snakemake --cores 2 --config source=reference         rebuild from the committed data/reference runs

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/extensions.yaml"


include: "workflow/common.smk"


rule all:
    input:
        "figures/REPORT.md",


rule train:
    """One experiment, one seed (Algorithms 1 and 2, IQL); resumes from its checkpoint when rerun.
    model.pt is its only declared output: Snakemake deletes a job's outputs before it runs it again, and
    the episodes.csv / evals.csv written so far must stay for the resume."""
    input:
        unpack(train_inputs),
    output:
        model="data/runs/{experiment}/seed{seed}/model.pt",
    params:
        out=out_dir_of,
        reuse=reuse_argument,
    log:
        "logs/train/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/train/{experiment}_seed{seed}.tsv"
    threads: THREADS
    resources:
        mem_mb=train_mem_mb,
        runtime=train_runtime,
    shell:
        "python -m paper_repro train --config {CONFIG_FILE} --experiment {wildcards.experiment} "
        "--seed {wildcards.seed} --out {params.out} --threads {threads} --quiet {params.reuse} > {log} 2>&1"


rule evaluate:
    """The greedy (or epsilon-greedy) policy on the fixed test starts, with eq. 8 noise sigma (Tables 3-5):
    {policy} is noise{sigma} or noise{sigma}_eps{epsilon} (common.smk: policy_label)."""
    wildcard_constraints:
        experiment=EXPERIMENT_PATTERN,
        policy=r"noise[0-9.]+(_eps[0-9.]+)?",
    input:
        model=model_of,
    output:
        summary="data/eval/{experiment}/seed{seed}_{policy}.json",
        episodes="data/eval/{experiment}/seed{seed}_{policy}.csv",
    params:
        policy=evaluate_arguments,
    log:
        "logs/evaluate/{experiment}_seed{seed}_{policy}.log",
    benchmark:
        "benchmarks/evaluate/{experiment}_seed{seed}_{policy}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} "
        "{params.policy} --out {output.summary} > {log} 2>&1"


rule evaluate_single_on_heavy:
    """The premise of Sec. 7.3 with a learned policy: the seed's Q_single driving one robot on the heavy
    pallet from the test starts (REPORT.md: it has to fail)."""
    input:
        model=q_single_model,
    output:
        summary=f"data/eval/{SINGLE_ON_HEAVY}/seed{{seed}}_noise0.json",
        episodes=f"data/eval/{SINGLE_ON_HEAVY}/seed{{seed}}_noise0.csv",
    log:
        f"logs/evaluate/{SINGLE_ON_HEAVY}_seed{{seed}}.log",
    benchmark:
        f"benchmarks/evaluate/{SINGLE_ON_HEAVY}_seed{{seed}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} "
        "--pallet-mass {HEAVY_PALLET} --name {SINGLE_ON_HEAVY} --out {output.summary} > {log} 2>&1"


rule evaluate_q_single_each:
    """Table 4's zero-shot baseline: the seed's Q_single on each of two robots, each acting on its own
    eq. 5 frames, no Q_multi, no training; with eq. 8 noise sigma (Table 5)."""
    input:
        model=q_single_model,
    output:
        summary=f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_noise{{sigma}}.json",
        episodes=f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_noise{{sigma}}.csv",
    log:
        f"logs/evaluate/{Q_SINGLE_EACH}_seed{{seed}}_noise{{sigma}}.log",
    benchmark:
        f"benchmarks/evaluate/{Q_SINGLE_EACH}_seed{{seed}}_noise{{sigma}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --robots 2 "
        "--pallet-mass {HEAVY_PALLET} --noise {wildcards.sigma} --name {Q_SINGLE_EACH} "
        "--out {output.summary} > {log} 2>&1"


rule table3:
    input:
        table3_evals(),
    output:
        "figures/table3.csv",
        "figures/table3.md",
    log:
        "logs/report/table3.log",
    benchmark:
        "benchmarks/report/table3.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report table3 {input} --out figures/table3 > {log} 2>&1"


rule table4:
    input:
        table4_evals(),
    output:
        "figures/table4.csv",
        "figures/table4.md",
    log:
        "logs/report/table4.log",
    benchmark:
        "benchmarks/report/table4.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report table4 {input} --out figures/table4 > {log} 2>&1"


rule table5:
    input:
        table5_evals(),
    output:
        "figures/table5.csv",
        "figures/table5.md",
    log:
        "logs/report/table5.log",
    benchmark:
        "benchmarks/report/table5.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report table5 {input} --out figures/table5 > {log} 2>&1"


rule fig5_single_reward:
    input:
        run_models(FIG5),
    output:
        "figures/fig5_single_reward.png",
        "figures/fig5_single_reward.pdf",
    log:
        "logs/report/fig5.log",
    benchmark:
        "benchmarks/report/fig5.tsv"
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "python -m paper_repro report fig5 {input} --out figures/fig5_single_reward > {log} 2>&1"


rule fig6_multi_reward:
    input:
        run_models(FIG6),
    output:
        "figures/fig6_multi_reward.png",
        "figures/fig6_multi_reward.pdf",
    log:
        "logs/report/fig6.log",
    benchmark:
        "benchmarks/report/fig6.tsv"
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "python -m paper_repro report fig6 {input} --out figures/fig6_multi_reward > {log} 2>&1"


rule fig_success_rates:
    input:
        "figures/table4.csv",
    output:
        "figures/fig_success_rates.png",
        "figures/fig_success_rates.pdf",
    log:
        "logs/report/fig_success_rates.log",
    benchmark:
        "benchmarks/report/fig_success_rates.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report fig-success {input} --out figures/fig_success_rates > {log} 2>&1"


rule fig_noise:
    input:
        "figures/table5.csv",
    output:
        "figures/fig_noise.png",
        "figures/fig_noise.pdf",
    log:
        "logs/report/fig_noise.log",
    benchmark:
        "benchmarks/report/fig_noise.tsv"
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report fig-noise {input} --out figures/fig_noise > {log} 2>&1"


rule fig7_sample_paths:
    """Evaluation episodes of region growing + reuse drawn as Figure 7 (re-simulated from model.pt)."""
    input:
        model=f"{run_dir(NOISE_EXPERIMENT, SEEDS[0])}/model.pt",
    output:
        "figures/fig7_sample_paths.png",
        "figures/fig7_sample_paths.pdf",
    params:
        episodes=" ".join(str(k) for k in FIG7_EPISODES),
    log:
        "logs/report/fig7.log",
    benchmark:
        "benchmarks/report/fig7.tsv"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro report fig7 --run {input.model} --episodes {params.episodes} "
        "--total {EVAL_EPISODES} --out figures/fig7_sample_paths > {log} 2>&1"


rule record:
    """A rerun recording of one evaluation episode (re-simulated from model.pt)."""
    input:
        model=model_of,
    output:
        "data/recordings/{experiment}_seed{seed}_ep{k}.rrd",
    log:
        "logs/record/{experiment}_seed{seed}_ep{k}.log",
    benchmark:
        "benchmarks/record/{experiment}_seed{seed}_ep{k}.tsv"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro record --run {input.model} --episodes {wildcards.k} --total {EVAL_EPISODES} "
        "--out-dir data/recordings > {log} 2>&1"


rule report:
    """figures/REPORT.md: every table and figure beside the paper's numbers, seeds, rule wall times."""
    input:
        tables=expand("figures/table{n}.md", n=[3, 4, 5]),
        figures=expand(
            "figures/{name}.png",
            name=["fig5_single_reward", "fig6_multi_reward", "fig7_sample_paths", "fig_success_rates", "fig_noise"],
        ),
        recordings=recordings(),
        runs=run_models(TABLE3 + TABLE4),
        single_on_heavy=q_single_evals(SINGLE_ON_HEAVY),
    output:
        "figures/REPORT.md",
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
