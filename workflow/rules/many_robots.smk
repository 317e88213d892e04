# Three and four robots (config many_robots, docs/many_robots.md): `snakemake --cores 2 many_robots`.
# For each N, the pallet built for N robots on the isotropic floor: the probes of N - 1 robots (it must not
# move) and each seed's Q_single on each of N - 1 robots (the learned premise check: it must fail) and on
# each of N robots (the untrained team that a trained Q for N robots has to beat).


rule probe_team:
    """Every probe of a team of `robots` robots against the pallet built for `pallet_for` (paper_repro.probes):
    how far each moves it in 60 s."""
    wildcard_constraints:
        robots=r"\d+",
        pallet_for=r"\d+",
    output:
        "data/many_robots/probes_{robots}robots_pallet_for{pallet_for}.json",
    params:
        pallet=team_pallet,
    log:
        "logs/many_robots/probes_{robots}robots_pallet_for{pallet_for}.log",
    benchmark:
        "benchmarks/many_robots/probes_{robots}robots_pallet_for{pallet_for}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro probe-pallet --config {CONFIG_FILE} --robots {wildcards.robots} "
        "--pallet-mass {params.pallet} --floor-friction isotropic --json > {output} 2> {log}"


rule evaluate_team:
    """A seed's Q_single on each of `robots` robots, each on its own frames, against the pallet built for
    `pallet_for`, from the fixed test starts: greedy and at each eval_epsilons."""
    wildcard_constraints:
        robots=r"\d+",
        pallet_for=r"\d+",
        seed=r"\d+",
    input:
        model=q_single_model,
    output:
        summaries=condition_outputs(team_dir("{robots}", "{pallet_for}") + "/seed{seed}", TEAM_CONDITIONS, ".json"),
    params:
        conditions=condition_arguments(TEAM_CONDITIONS),
        pallet=team_pallet,
    log:
        "logs/many_robots/team_{robots}robots_pallet_for{pallet_for}_seed{seed}.log",
    benchmark:
        "benchmarks/many_robots/team_{robots}robots_pallet_for{pallet_for}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime(TEAM_CONDITIONS),
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "--robots {wildcards.robots} --pallet-mass {params.pallet} --floor-friction isotropic "
        "--name q_single_team {params.conditions} > {log} 2>&1"


rule train_team:
    """One run of three or four robots (config many_robots.experiments), as rule train: resumes from its
    checkpoint when rerun, model.pt its only declared output."""
    wildcard_constraints:
        experiment=experiment_pattern(sorted(TEAM_RUNS)),
        seed=r"\d+",
    input:
        unpack(train_inputs),
    output:
        model="data/many_robots/runs/{experiment}/seed{seed}/model.pt",
    params:
        reuse=reuse_argument,
    log:
        "logs/many_robots/train_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/many_robots/train_{experiment}_seed{seed}.tsv"
    threads: THREADS
    priority: TRAIN_PRIORITY
    resources:
        mem_mb=train_mem_mb,
        runtime=train_runtime,
    shell:
        "python -m paper_repro train --config {CONFIG_FILE} --experiment {wildcards.experiment} "
        "--seed {wildcards.seed} --out data/many_robots/runs/{wildcards.experiment}/seed{wildcards.seed} "
        "--threads {threads} --quiet {params.reuse} > {log} 2>&1"


rule evaluate_team_run:
    """A run of three or four robots from the fixed test starts: its final network greedy and at each
    eval_epsilons, its best validated network greedy."""
    wildcard_constraints:
        experiment=experiment_pattern(sorted(TEAM_RUNS)),
        seed=r"\d+",
    input:
        model="data/many_robots/runs/{experiment}/seed{seed}/model.pt",
    output:
        summaries=condition_outputs("data/many_robots/runs/{experiment}/seed{seed}/eval", TEAM_CONDITIONS, ".json"),
        best="data/many_robots/runs/{experiment}/seed{seed}/eval_best_noise0.json",
    params:
        conditions=condition_arguments(TEAM_CONDITIONS),
        best_model="data/many_robots/runs/{experiment}/seed{seed}/model_best.pt",
    log:
        "logs/many_robots/evaluate_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/many_robots/evaluate_{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([*TEAM_CONDITIONS, (0, None)]),
    shell:
        "(python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "{params.conditions} && python -m paper_repro evaluate --run {params.best_model} "
        "--episodes {EVAL_EPISODES} --threads {threads} --out {output.best}) > {log} 2>&1"


rule record_team_run:
    """Rerun recordings of a run of three or four robots: its final network's evaluation episodes
    (record_episodes), from one re-simulation of its evaluation."""
    wildcard_constraints:
        experiment=experiment_pattern(sorted(TEAM_RUNS)),
        seed=r"\d+",
    input:
        model=team_model,
    output:
        [f"data/recordings/many_robots/{{experiment}}_seed{{seed}}_ep{k}.rrd" for k in RECORD_EPISODES],
    params:
        episodes=episode_list(RECORD_EPISODES),
    log:
        "logs/many_robots/record_{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/many_robots/record_{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro record --run {input.model} --episodes {params.episodes} --threads {threads} "
        "--total {EVAL_EPISODES} --out-dir data/recordings/many_robots > {log} 2>&1"


rule figure_many_robots:
    """Greedy success against the number of robots (1-4), one line per method (report fig-many-robots)."""
    input:
        many_robots_figure_inputs(),
    output:
        report("figures/many_robots.png", caption="../report/figure.rst", category="Figures", labels={"figure": "many_robots"}),
        "figures/many_robots.pdf",
    log:
        "logs/report/many_robots.log",
    benchmark:
        "benchmarks/report/many_robots.tsv"
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "python -m paper_repro report fig-many-robots {input} --config {CONFIG_FILE} --out figures/many_robots > {log} 2>&1"


rule many_robots:
    """Three and four robots: every probe, team evaluation, run and its evaluations of config many_robots, and
    the figure of success against N."""
    input:
        many_robots_outputs(),
