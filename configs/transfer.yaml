# Zero-shot size transfer and failed modules of per-catom policies (issue 21).
#   python -m agents.transfer bench configs/transfer.yaml --train   # train missing, evaluate
#   python -m agents.transfer report configs/transfer.yaml          # docs page from the JSON
#   python -m agents.transfer evaluate --model agents/models/transfer/pump-energy/nb_s0.zip \
#       --set Nz=512 --json out/nb512.json
title: "Per-catom policies: zero-shot size transfer and failed modules"
intro: >
  One parameter-shared policy per catom, trained small on the analytic fidelity and run at
  every size without retraining. Each row is the return per episode of the env at that
  size (deterministic; 5 seeds = 5 trained models, one episode each; runs marked with 2
  seeds in the config were tried on 2). `rule` is the paper's fixed schedule (the zero
  action). Budgets: every run 100k agent steps (SB3 samples, one per catom per env step)
  unless its name or the run list says otherwise (`-200k`, `-400k`, `-1m`); `atN` is the
  same architecture trained at size N with the same agent steps (fewer episodes),
  `atN-env` with the same env steps (episodes) as the small 100k run (N/n_small x the
  agent steps). Runs with several sizes: `curriculum` one size after the other,
  `random` the size (and with a list of fractions the failed fraction) drawn per PPO
  rollout of 128 env steps, `mixed` every size side by side in each rollout.
  `progress`: observation `local_progress` (the local layout and the stroke's progress).
  Trained on the analytic fidelity with SB3 PPO (n_steps 128, batch 256, 10 epochs,
  lr 3e-4, gamma 0.98, log std -2: exploration around the rule), one process,
  single-threaded torch.
findings: >
  (From the run of this page.) Trained small and run zero-shot, the per-catom policies
  beat the fixed rule at every larger size tried, up to Nz = 512 (pump, 512 agents) and
  square 512x1 (1024 agents), on all three tasks. Retention, pump energy task: the gap
  against the at-size runs with the small run's episodes (`atN-env`, N/6 x its agent
  steps) was mostly training budget. At equal agent steps (equal compute and PPO gradient
  steps) the small-trained neighbourhood policy retains 0.85 at 2x, 2.88 at 4x and 5.40 at
  10x with 100k agent steps, 0.70 at 2x with 200k (sizes drawn at random), 0.75 at 4x
  with 400k (0.71 with random sizes, 0.90 with random sizes and the progress entry), and
  3.09 at 10x with 1M (nb-1m, 5 seeds): training at Nz = 60 is the hard part (at60-env,
  1M agent steps, 5 seeds: -18.63 ± 3.11 against the rule's -21.28, one seed of five
  clearly above the rule). So the >= 0.7 target at 10x holds at every budget tried, and
  >= 0.9 up to 4x holds at 100k and, at 400k, only for random sizes with the progress
  entry (at 2x with 200k: 0.70 with random sizes, 0.60 with random sizes and the
  progress entry; none of the 200k and 400k runs reaches 0.9 at both 2x and 4x).
  With 1M agent steps at Nz = 6 (more than the at12-env and at24-env runs' 200k and
  400k) it retains 1.04 at 2x and 0.86 at 4x against them. Size randomisation per PPO rollout helps at 100k
  agent steps (Nz = 24: -2.68 against -4.97 trained at Nz = 6 alone; Nz = 60: -15.74
  against -19.27) and is within seed noise of training at Nz = 6 alone at 400k. The
  progress entry (observation local_progress, Delta H / stroke): the local layout already
  carries the cycle phase and each module's reattachment count (a coarse stroke
  progress); alone (100k, 2 seeds) its gains are within seed noise; with random sizes at
  400k it cuts the seed spread (Nz = 24: std 0.66 against 2.23; Nz = 60: 1.67 against
  5.66) and gives the only 4x retention >= 0.9 at equal agent steps, but at 200k it
  does not help (2x: 0.60 against 0.70; Nz = 24 std 2.40), so that 0.90 may be partly
  seed luck. All sizes side by
  side in every rollout (`mixed`) did not learn (it stays at the rule), with 128- or
  32-step rollouts (the latter about nb's samples per PPO update), so the number of
  updates is not the cause. Nor is the side-by-side vec env: `mixed` over one size trains
  the plain run's model bit for bit (a test), and over two copies of Nz = 6 it learns
  (one seed, 100k agent steps: 6.20 at Nz = 6 against the rule's 5.63). Which sizes share
  the training matters: mixed [4, 6] and [6, 12] stay at the rule (5.77, 5.67), and so
  does random [4, 6] (5.63), while random [6, 12] learns (7.92); single seeds, so not
  conclusive (scratch runs, not shipped). Curriculum training with the budget
  split equally over 4 sizes stays the weakest of the rest. Square lift: trained at 4x1
  with 200k agent steps the policy retains 0.82 at 8x1 against at8-env (200k); drawing
  the size from Nz = 3-6 made it worse (0.44). Pump lift: the neighbourhood policy
  trained at Nz = 6 falls below the rule at Nz = 4 (6.23 against 15.84); trained with the
  size drawn from Nz = 4-12 it beats the rule at every size on the mean (Nz = 4: 16.06
  against 15.84, but 2 of 5 seeds below the rule there). Failed modules: in the pump a
  held failed module is blocked at its reattachment point and every module below it
  stops pushing (the M-III chain), so the force per working module drops to 0.4-0.6
  (pump energy) and 0.8-0.9 (pump lift) of the intact column for the rule and the
  policies alike. Pump energy: the policy
  trained with 20 % failures beats the rule at every fraction, by less than the policy
  trained without them. Pump lift: trained with 20 % failures it loses to the rule at Nz
  = 24 with 30 % failed (-2.41 against -2.27), and the policy trained without failures at
  Nz = 6 with 30 % (0.27 against 2.59); trained with the size and the failed fraction
  (0, 0.1, 0.2, 0.3) drawn per rollout (nb-fail-random, 5 seeds) it beats the rule at
  every size and at every failed fraction, at the price of a smaller gain without
  failures (Nz = 6: 8.81 against nb's 17.03). In the DEM (pump Nz = 4-10, square 4x1
  and 8x2, 5 seeds each, the converged re-check where run): nb-fail-random beats the rule
  with every seed at every pump size, also with modules 3 and 7 of 10 failed; the square
  lift policy trained at 4x1 (nb-200k) beats it with every seed at 4x1 and zero-shot at
  8x2 (elastic 12.44 +- 1.75 against -3.57); the pump energy policy trained at Nz = 6 (nb)
  beats it on the mean at every size (4 or 5 of 5 seeds). The pump energy policies trained
  with random sizes, the best on the analytic fidelity, do not survive the change of
  model at the small sizes: at Nz = 4 nb-random-400k returns 6.59 +- 1.40 converged
  against the rule's 7.66 (analytic 9.02 against 7.95), nb-random-progress-400k 4.74 +-
  2.05; at Nz = 10 both stay above the rule on the mean.
seeds: 5
models_dir: agents/models/transfer
out_json: docs/transfer.json
out_md: docs/transfer.md
out_png: docs/transfer.png
train:
  agent_steps: 100000
  rows: 12          # SB3 rows (copies x agents) per step: copies = round(rows / n)
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.98
tasks:
  - name: pump-energy
    scene: pump
    size_key: Nz
    env_kwargs: {mu: 0.04, task: push, w_energy: 0.8}
    why: Push with an energy cost of 0.8 (the RL benchmark's pump6-energy-multiagent).
    runs:
      - {name: nb, arch: neighbourhood, sizes: [6]}
      - {name: mlp-local, arch: mlp, observation: local, sizes: [6]}
      - {name: curriculum, arch: neighbourhood, sizes: [4, 6, 12, 24]}
      - {name: at12, arch: neighbourhood, sizes: [12]}
      - {name: at24, arch: neighbourhood, sizes: [24]}
      # trained at size with the same env steps (episodes) as the small run: n/6 x the
      # agent steps
      - {name: at12-env, arch: neighbourhood, sizes: [12], agent_steps: 200000}
      - {name: at24-env, arch: neighbourhood, sizes: [24], agent_steps: 400000}
      - {name: nb-fail, arch: neighbourhood, sizes: [6], failed_modules: 0.2}
      # the two retention fixes: the stroke's progress in the observation, the size drawn
      # at random during training (random: per PPO rollout; mixed: all sizes side by side)
      - {name: nb-progress, arch: neighbourhood, observation: local_progress, sizes: [6],
         seeds: 2}
      - {name: nb-mixed, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: mixed, seeds: 2}
      # mixed with rollouts of 32 env steps: about nb's samples per PPO update (52 rows)
      - {name: nb-mixed-32, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: mixed,
         n_steps: 32, seeds: 2}
      - {name: nb-random, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: random,
         seeds: 2}
      # trained small with the agent steps (compute) of the at-size runs with nb's episodes
      - {name: nb-400k, arch: neighbourhood, sizes: [6], agent_steps: 400000}
      - {name: nb-random-200k, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: random,
         agent_steps: 200000}
      - {name: nb-random-400k, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: random,
         agent_steps: 400000}
      - {name: nb-random-progress-200k, arch: neighbourhood, observation: local_progress,
         sizes: [4, 6, 8, 12], sampling: random, agent_steps: 200000}
      - {name: nb-random-progress-400k, arch: neighbourhood, observation: local_progress,
         sizes: [4, 6, 8, 12], sampling: random, agent_steps: 400000}
      - {name: nb-1m, arch: neighbourhood, sizes: [6], agent_steps: 1000000}
      # 10x the training size: same agent steps, same env steps (episodes) as nb
      - {name: at60, arch: neighbourhood, sizes: [60]}
      - {name: at60-env, arch: neighbourhood, sizes: [60], agent_steps: 1000000}
    transfer: [nb, mlp-local, curriculum, nb-progress, nb-mixed, nb-mixed-32, nb-random,
               nb-random-200k, nb-random-progress-200k, nb-400k, nb-random-400k,
               nb-random-progress-400k, nb-1m]
    # the runs of docs/transfer.png (default: every transfer run)
    plot: [nb, nb-random, nb-random-200k, nb-random-progress-200k, nb-400k,
           nb-random-progress-400k, nb-1m]
    at_size: {6: [nb], 12: [at12, at12-env], 24: [at24, at24-env], 60: [at60, at60-env]}
    eval_sizes: [4, 6, 10, 12, 24, 60, 512]
    reference:
      10: {name: rlbench-single, return: 6.12, source: "the RL benchmark's single-agent PPO
           trained at Nz = 10, pump10-energy, 5 seeds, docs/rl-benchmark.md"}
    failures: {sizes: [6, 24], fractions: [0.1, 0.2, 0.3], runs: [nb, nb-fail],
               episodes: 5, bond: hold}
    shipped:
      # the RL benchmark's shared PPO (observation "global": own row + globals + position)
      - {name: rlbench-global, path: "agents/models/rl-benchmark/pump6-energy-multiagent/ppo_s{seed}.zip",
         observation: global, sizes: [6]}
  - name: square-lift-energy
    scene: square
    size_key: Nz
    env_kwargs: {Nx: 1, mu: 0.1, task: lift, w_energy: 0.3}
    why: >
      Lift the default payload (0.8 of the rule's lift capacity at each size) with an energy
      cost of 0.3: full torque is more than the payload needs (the RL benchmark's
      square8x2-lift-energy at square 4x1 .. 512x1).
    runs:
      - {name: nb, arch: neighbourhood, sizes: [4]}
      - {name: mlp-local, arch: mlp, observation: local, sizes: [4]}
      - {name: curriculum, arch: neighbourhood, sizes: [4, 6, 8, 16]}
      - {name: at8, arch: neighbourhood, sizes: [8]}
      - {name: at16, arch: neighbourhood, sizes: [16]}
      - {name: at8-env, arch: neighbourhood, sizes: [8], agent_steps: 200000}
      # trained small with at8-env's agent steps; and with the size drawn per rollout
      - {name: nb-200k, arch: neighbourhood, sizes: [4], agent_steps: 200000}
      - {name: nb-random-200k, arch: neighbourhood, sizes: [3, 4, 5, 6], sampling: random,
         agent_steps: 200000, seeds: 2}
    transfer: [nb, mlp-local, curriculum, nb-200k, nb-random-200k]
    plot: [nb, nb-200k]
    at_size: {4: [nb], 8: [at8, at8-env], 16: [at16]}
    eval_sizes: [4, 8, 16, 40, 512]
  - name: pump-lift-energy
    scene: pump
    size_key: Nz
    env_kwargs: {mu: 0.04, task: lift, w_energy: 0.3}
    why: >
      Lift the default payload (0.8 of the rule's lift capacity) with an energy cost of 0.3
      (the RL benchmark's pump10-lift-energy at Nz = 4 .. 512).
    runs:
      - {name: nb, arch: neighbourhood, sizes: [6]}
      - {name: mlp-local, arch: mlp, observation: local, sizes: [6]}
      - {name: curriculum, arch: neighbourhood, sizes: [4, 6, 12, 24]}
      - {name: at12, arch: neighbourhood, sizes: [12]}
      - {name: at24, arch: neighbourhood, sizes: [24]}
      - {name: at12-env, arch: neighbourhood, sizes: [12], agent_steps: 200000}
      - {name: nb-fail, arch: neighbourhood, sizes: [6], failed_modules: 0.2}
      - {name: nb-random, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: random}
      - {name: nb-progress, arch: neighbourhood, observation: local_progress, sizes: [6],
         seeds: 2}
      # size and failed fraction drawn per rollout
      - {name: nb-fail-random, arch: neighbourhood, sizes: [4, 6, 8, 12], sampling: random,
         failed_modules: [0.0, 0.1, 0.2, 0.3]}
    transfer: [nb, mlp-local, curriculum, nb-random, nb-progress, nb-fail-random]
    plot: [nb, nb-random, nb-fail-random]
    at_size: {6: [nb], 12: [at12, at12-env], 24: [at24]}
    eval_sizes: [4, 6, 12, 24, 60, 512]
    failures: {sizes: [6, 24], fractions: [0.1, 0.2, 0.3],
               runs: [nb, nb-fail, nb-random, nb-fail-random],
               episodes: 5, bond: hold}
dem:
  # one deterministic episode per seed of policy and rule; "converged": the RL benchmark's
  # converged program; failed_modules in a set: module indices (deterministic)
  rows:
    - {task: pump-energy, run: nb, seed: 0, fidelities: [rigid-frames, elastic, elastic converged],
       sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}]}
    - {task: pump-energy, run: nb, seeds: [1, 2, 3, 4], fidelities: [elastic, elastic converged],
       sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}]}
    - {task: pump-energy, run: nb-random-progress-400k, seeds: [0, 1, 2, 3, 4],
       fidelities: [elastic, elastic converged], sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}]}
    - {task: pump-energy, run: nb-random-400k, seeds: [0, 1, 2, 3, 4],
       fidelities: [elastic, elastic converged], sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}]}
    - {task: pump-lift-energy, run: nb, seed: 0, fidelities: [elastic, elastic converged],
       sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}]}
    - {task: pump-lift-energy, run: nb-fail-random, seeds: [0, 1, 2, 3, 4],
       fidelities: [elastic, elastic converged],
       sets: [{Nz: 4}, {Nz: 6}, {Nz: 10}, {Nz: 10, failed_modules: [3, 7]}]}
    - {task: square-lift-energy, run: nb, seed: 0, fidelities: [elastic],
       sets: [{Nz: 4, Nx: 1}, {Nz: 8, Nx: 2}]}
    - {task: square-lift-energy, run: nb-200k, seeds: [0, 1, 2, 3, 4],
       fidelities: [rigid-frames, elastic, elastic converged], sets: [{Nz: 4, Nx: 1}]}
    - {task: square-lift-energy, run: nb-200k, seeds: [0, 1, 2, 3, 4],
       fidelities: [rigid-frames, elastic], sets: [{Nz: 8, Nx: 2}]}
