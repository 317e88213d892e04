# The screens (config screening): their runs trained into data/screens/{dir}/{experiment}/seed{k}/, each
# evaluated into its own directory as the committed screens in data/reference/{dir}/ are, and tabled into
# figures/screens/{screen}.md. `snakemake --cores 2 screening` builds every screen, `screen_NAME` one;
# with `--config source=reference` the tables come from the committed runs without training.


rule train_screen:
    """One run of a screen, resolved on the default its screen ran on (`train --screened`: screening.default;
    or the config's own); resumes from its checkpoint when rerun (model.pt is its only declared output, as
    rule train's)."""
    wildcard_constraints:
        directory=experiment_pattern(sorted(SCREEN_DIRS)),
        seed=r"\d+",
    input:
        unpack(screen_train_inputs),
    output:
        model="data/screens/{directory}/{experiment}/seed{seed}/model.pt",
    params:
        out=screen_out_dir,
        reuse=screen_reuse_argument,
        default=screen_default_argument,
    log:
        "logs/screens/train/{directory}_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/screens/train/{directory}_{experiment}_seed{seed}.tsv"
    threads: THREADS
    priority: TRAIN_PRIORITY
    resources:
        mem_mb=screen_train_mem_mb,
        runtime=screen_train_runtime,
    shell:
        "python -m paper_repro train --config {CONFIG_FILE} {params.default} --experiment {wildcards.experiment} "
        "--seed {wildcards.seed} --out {params.out} --threads {threads} --quiet {params.reuse} > {log} 2>&1"


rule evaluate_screen:
    """A screen's run on the fixed test starts: its final network greedy and at each eval_epsilons, its best
    validated network greedy, and the anatomy of the final network's failures."""
    wildcard_constraints:
        directory=experiment_pattern(sorted(SCREEN_DIRS)),
        seed=r"\d+",
    input:
        model="data/screens/{directory}/{experiment}/seed{seed}/model.pt",
    output:
        summaries=condition_outputs("data/screens/{directory}/{experiment}/seed{seed}/eval", SCREEN_CONDITIONS, ".json"),
        best="data/screens/{directory}/{experiment}/seed{seed}/eval_best_noise0.json",
        anatomy="data/screens/{directory}/{experiment}/seed{seed}/anatomy_noise0.json",
    params:
        conditions=condition_arguments(SCREEN_CONDITIONS),
        best_model=screen_best_model,
    log:
        "logs/screens/evaluate/{directory}_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/screens/evaluate/{directory}_{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([*SCREEN_CONDITIONS, (0, None), (0, None)]),
    shell:
        "(python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "{params.conditions} && "
        "python -m paper_repro evaluate --run {params.best_model} --episodes {EVAL_EPISODES} "
        "--threads {threads} --out {output.best} && "
        "python -m paper_repro anatomy --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "--out {output.anatomy}) > {log} 2>&1"


rule evaluate_screen_noise:
    """A screen's run under eq. 8 noise (its screen's `noise`), greedy, on the fixed test starts."""
    wildcard_constraints:
        directory=experiment_pattern(sorted(SCREEN_DIRS)),
        seed=r"\d+",
        sigma=experiment_pattern(SCREEN_NOISE),
    input:
        model="data/screens/{directory}/{experiment}/seed{seed}/model.pt",
    output:
        summaries=["data/screens/{directory}/{experiment}/seed{seed}/eval_noise{sigma}.json"],
    log:
        "logs/screens/evaluate/{directory}_{experiment}_seed{seed}_noise{sigma}.log",
    benchmark:
        "benchmarks/screens/evaluate/{directory}_{experiment}_seed{seed}_noise{sigma}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([(0, None)]),
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "--condition {wildcards.sigma} {output.summaries} > {log} 2>&1"


rule cooperation_screen:
    """Where a two-robot screen run's robots push (paper_repro.analysis.cooperation), greedy."""
    wildcard_constraints:
        directory=experiment_pattern(sorted(SCREEN_DIRS)),
        experiment=experiment_pattern(screen_experiments(2)),
        seed=r"\d+",
    input:
        model="data/screens/{directory}/{experiment}/seed{seed}/model.pt",
    output:
        "data/screens/{directory}/{experiment}/seed{seed}/cooperation_noise0.json",
    log:
        "logs/screens/cooperation/{directory}_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/screens/cooperation/{directory}_{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([(0, None)]),
    shell:
        "python -m paper_repro cooperation --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "--out {output} > {log} 2>&1"


rule evaluate_screen_pair:
    """A one-robot screen run's Q_single on each of two robots (the pair, heavy pallet) greedy and at each
    eval_epsilons, the anatomy of the pair's failures, and one robot alone on the heavy pallet."""
    wildcard_constraints:
        directory=experiment_pattern(sorted(SCREEN_DIRS)),
        experiment=experiment_pattern(screen_experiments(1)),
        seed=r"\d+",
    input:
        model="data/screens/{directory}/{experiment}/seed{seed}/model.pt",
    output:
        summaries=condition_outputs(
            f"data/screens/{{directory}}/{{experiment}}/seed{{seed}}/{Q_SINGLE_EACH}", SCREEN_CONDITIONS, ".json"
        ),
        anatomy=f"data/screens/{{directory}}/{{experiment}}/seed{{seed}}/anatomy_{Q_SINGLE_EACH}_noise0.json",
        heavy="data/screens/{directory}/{experiment}/seed{seed}/single_on_heavy_noise0.json",
    params:
        conditions=condition_arguments(SCREEN_CONDITIONS),
    log:
        "logs/screens/evaluate/{directory}_{experiment}_seed{seed}_pair.log",
    benchmark:
        "benchmarks/screens/evaluate/{directory}_{experiment}_seed{seed}_pair.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([*SCREEN_CONDITIONS, (0, None), (0, None)]),
    shell:
        "(python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --robots 2 "
        "--threads {threads} --pallet-mass {HEAVY_PALLET} --name {Q_SINGLE_EACH} {params.conditions} && "
        "python -m paper_repro anatomy --run {input.model} --episodes {EVAL_EPISODES} --pair "
        "--threads {threads} --out {output.anatomy} && "
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "--pallet-mass {HEAVY_PALLET} --name {SINGLE_ON_HEAVY} --out {output.heavy}) > {log} 2>&1"


rule screen_table:
    """A screen's table (figures/screens/{screen}.md, report.docs.screen_block) from its runs' files."""
    wildcard_constraints:
        screen=experiment_pattern(sorted(SCREENS)),
    input:
        screen_table_inputs,
    output:
        "figures/screens/{screen}.md",
    params:
        runs=screen_table_runs,
    log:
        "logs/screens/{screen}_table.log",
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m paper_repro report screen {params.runs} --out {output} > {log} 2>&1"


rule screening:
    """Every screen's table."""
    input:
        expand("figures/screens/{screen}.md", screen=SCREENS),


for _screen in SCREENS:

    rule:
        name:
            f"screen_{_screen}"
        input:
            f"figures/screens/{_screen}.md",
