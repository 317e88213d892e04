# Evaluations on the fixed test starts (Tables 3-5): the trained runs, and the Q_single of each seed
# beyond its own experiment.


rule evaluate:
    """The greedy (or epsilon-greedy) policy on the fixed test starts, with eq. 8 noise sigma (Tables 3-5):
    {policy} is noise{sigma} or noise{sigma}_eps{epsilon} (common.smk: policy_label)."""
    wildcard_constraints:
        experiment=EXPERIMENT_PATTERN,
        policy=POLICY_PATTERN,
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
    eq. 5 frames, no Q_multi, no training; {policy} as in rule evaluate (eq. 8 noise for Table 5, epsilon
    for Table 4)."""
    wildcard_constraints:
        policy=POLICY_PATTERN,
    input:
        model=q_single_model,
    output:
        summary=f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_{{policy}}.json",
        episodes=f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_{{policy}}.csv",
    params:
        policy=evaluate_arguments,
    log:
        f"logs/evaluate/{Q_SINGLE_EACH}_seed{{seed}}_{{policy}}.log",
    benchmark:
        f"benchmarks/evaluate/{Q_SINGLE_EACH}_seed{{seed}}_{{policy}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --robots 2 "
        "--pallet-mass {HEAVY_PALLET} {params.policy} --name {Q_SINGLE_EACH} "
        "--out {output.summary} > {log} 2>&1"
