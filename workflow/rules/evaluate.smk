# Evaluations on the fixed test starts (Tables 3-5): the trained runs, and the Q_single of each seed
# beyond its own experiment. One job per network plays all of its conditions on one simulator
# (`evaluate --condition SIGMA[:EPSILON] OUT.json ...`), each file as a one-condition evaluation writes it.


rule evaluate:
    """A trained network of Tables 3 and 4 on the fixed test starts, greedy and with each epsilon of
    eval_epsilons: data/eval/{experiment}/seed{seed}_{policy}.json and .csv, {policy} noise0 or
    noise0_eps{epsilon} (common.smk: GREEDY_AND_EPSILONS, policy_label)."""
    wildcard_constraints:
        experiment=experiment_pattern([e for e in EXPERIMENTS if e not in TABLE5]),
        seed=r"\d+",
    input:
        model=model_of,
    output:
        summaries=condition_outputs("data/eval/{experiment}/seed{seed}", GREEDY_AND_EPSILONS, ".json"),
        episodes=condition_outputs("data/eval/{experiment}/seed{seed}", GREEDY_AND_EPSILONS, ".csv"),
    params:
        conditions=condition_arguments(GREEDY_AND_EPSILONS),
    log:
        "logs/evaluate/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/evaluate/{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime(GREEDY_AND_EPSILONS),
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} "
        "--threads {threads} {params.conditions} > {log} 2>&1"


use rule evaluate as evaluate_noise_sweep with:
    # A network of Table 5 (region growing + reuse and its remedies): as rule evaluate, and also greedy
    # under eq. 8 noise with each sigma of noise_sigmas (common.smk: NOISE_SWEEP).
    wildcard_constraints:
        experiment=experiment_pattern(TABLE5),
        seed=r"\d+",
    output:
        summaries=condition_outputs("data/eval/{experiment}/seed{seed}", NOISE_SWEEP, ".json"),
        episodes=condition_outputs("data/eval/{experiment}/seed{seed}", NOISE_SWEEP, ".csv"),
    params:
        conditions=condition_arguments(NOISE_SWEEP),
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime(NOISE_SWEEP),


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
        runtime=evaluate_runtime([(0, None)]),
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} "
        "--threads {threads} --pallet-mass {HEAVY_PALLET} --name {SINGLE_ON_HEAVY} --out {output.summary} "
        "> {log} 2>&1"


rule evaluate_q_single_each:
    """Table 4's zero-shot baseline: the seed's Q_single on each of two robots, each acting on its own
    eq. 5 frames, no Q_multi, no training; the conditions of Tables 4 and 5 (common.smk: NOISE_SWEEP)."""
    wildcard_constraints:
        seed=r"\d+",
    input:
        model=q_single_model,
    output:
        summaries=condition_outputs(f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}", NOISE_SWEEP, ".json"),
        episodes=condition_outputs(f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}", NOISE_SWEEP, ".csv"),
    params:
        conditions=condition_arguments(NOISE_SWEEP),
    log:
        f"logs/evaluate/{Q_SINGLE_EACH}_seed{{seed}}.log",
    benchmark:
        f"benchmarks/evaluate/{Q_SINGLE_EACH}_seed{{seed}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime(NOISE_SWEEP),
    shell:
        "python -m paper_repro evaluate --run {input.model} --episodes {EVAL_EPISODES} --robots 2 "
        "--threads {threads} --pallet-mass {HEAVY_PALLET} --name {Q_SINGLE_EACH} {params.conditions} "
        "> {log} 2>&1"


rule anatomy:
    """Why a trained network's greedy test episodes fail (paper_repro.analysis.anatomy): for each failed
    start, which robots end still or at a wall, their travel and the pallet's move."""
    wildcard_constraints:
        experiment=experiment_pattern(EXPERIMENTS),
        seed=r"\d+",
    input:
        model=model_of,
    output:
        "data/eval/{experiment}/seed{seed}_anatomy_noise0.json",
    params:
        pair="",
    log:
        "logs/anatomy/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/anatomy/{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([(0, None)]),
    shell:
        "python -m paper_repro anatomy --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "{params.pair} --out {output} > {log} 2>&1"


use rule anatomy as anatomy_q_single_each with:
    # The same for Table 4's baseline: the seed's Q_single on each of two robots, the heavy pallet.
    wildcard_constraints:
        seed=r"\d+",
    input:
        model=q_single_model,
    output:
        f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_anatomy_noise0.json",
    params:
        pair="--pair",
    log:
        f"logs/anatomy/{Q_SINGLE_EACH}_seed{{seed}}.log",
    benchmark:
        f"benchmarks/anatomy/{Q_SINGLE_EACH}_seed{{seed}}.tsv"


rule cooperation:
    """Whether a two-robot network's robots push together (paper_repro.analysis.cooperation): over every
    greedy test episode, how long they stay at one face, adjacent or opposite faces, or one alone, and the
    angle of their pushes to the goal, its failures and successes apart."""
    wildcard_constraints:
        experiment=experiment_pattern(TWO_ROBOT_EXPERIMENTS),
        seed=r"\d+",
    input:
        model=model_of,
    output:
        "data/eval/{experiment}/seed{seed}_cooperation_noise0.json",
    params:
        pair="",
    log:
        "logs/cooperation/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/cooperation/{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=evaluate_runtime([(0, None)]),
    shell:
        "python -m paper_repro cooperation --run {input.model} --episodes {EVAL_EPISODES} --threads {threads} "
        "{params.pair} --out {output} > {log} 2>&1"


use rule cooperation as cooperation_q_single_each with:
    # The same for Table 4's baseline: the seed's Q_single on each of two robots, the heavy pallet.
    wildcard_constraints:
        seed=r"\d+",
    input:
        model=q_single_model,
    output:
        f"data/eval/{Q_SINGLE_EACH}/seed{{seed}}_cooperation_noise0.json",
    params:
        pair="--pair",
    log:
        f"logs/cooperation/{Q_SINGLE_EACH}_seed{{seed}}.log",
    benchmark:
        f"benchmarks/cooperation/{Q_SINGLE_EACH}_seed{{seed}}.tsv"
