# RL benchmark task suite (issue 13): do trained policies beat the paper's fixed scheduling
# rules, where, and by how much?
#   python -m agents.benchmark configs/rl_benchmark.yaml            # evaluate (load models)
#   python -m agents.benchmark configs/rl_benchmark.yaml --train    # train missing models
#   python -m agents.benchmark configs/rl_benchmark.yaml --tasks pump10-energy --train
# Writes docs/rl-benchmark.md + docs/rl-benchmark.json, per task docs/rl-benchmark/<task>.json
# and <task>_curve.png; models in agents/models/rl-benchmark/<task>/<algo>_s<seed>.zip
# (re-evaluate one with: python -m agents.evaluate --model PATH).
title: "RL benchmark: trained policies against the paper's fixed rules"
intro: >
  Each task is one env id with kwargs; each row says why learning has room there (or why it
  should not). Every number below comes from the command at the end of this page; the DEM
  rows are one deterministic episode per scripted policy (the DEM env has no randomness).
  DEM rows are re-checked by replaying each recorded action trajectory open loop: with the
  converged relaxation program (each point refined from the env's history), the slow
  relaxation program (the whole history 4x slower), the other fidelities and, where listed,
  the implicit solver on finer loading paths (`implicit n=N`: N sub-increments per env
  step). Near the wedging friction the column's passage through a dead centre depends on
  the loading path; a gain that only the env's own path shows is the path's.
seeds: 5
models_dir: agents/models/rl-benchmark
results_dir: docs/rl-benchmark
out_md: docs/rl-benchmark.md
out_json: docs/rl-benchmark.json
train_defaults:
  ppo:
    total_timesteps: 30000
    n_envs: 4
    eval_every: 2000
    checkpoint_every: 10000
    # exploration around the paper's rule (the zero action): std 0.135; the default std 1
    # makes 74 % of the sampled reconnection choices hold/release and PPO drifts below the
    # rule (pump10-energy seed 0, 30k steps: 1.77 vs 3.07 at 16k steps with this setting)
    policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}
    algo_kwargs: {n_steps: 256, batch_size: 256, n_epochs: 10, learning_rate: 0.0003,
                  gamma: 0.98, ent_coef: 0.0}
  sac:
    total_timesteps: 20000
    n_envs: 1
    eval_every: 2000
    checkpoint_every: 5000
    policy_kwargs: {net_arch: [64, 64]}
    algo_kwargs: {learning_starts: 1000, batch_size: 256, gamma: 0.98, train_freq: 4,
                  gradient_steps: 1}
tasks:
  - name: pump10-energy
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: push, w_energy: 0.8}
    why: >
      Push with an energy cost of 0.8 per unit of input work: the paper's rule spends +tau
      on every module at every phase, also where a module's local efficiency is below
      w_energy, so switching torque off there raises the return.
    room: "yes: the rule ignores the energy cost"
    policies: [fixed, random, release-pulse, greedy, ppo, sac]
    train:
      ppo: {total_timesteps: 40000}
      sac: {total_timesteps: 15000, seeds: 2}
  - name: pump10-lift-energy
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: lift, w_energy: 0.3}
    payload_per_module: 0.35  # tau/r per module, below the scene's minimum capacity 0.42
    why: >
      Lift a payload of 0.35 tau/r per module (the fixed rule's capacity never falls below
      0.42) with an energy cost of 0.3: full torque is more than the payload needs.
    room: "yes: the smallest torque that carries the payload costs less energy"
    policies: [fixed, random, min-torque, greedy, ppo]
    train:
      ppo: {total_timesteps: 40000}
  # --- the same two pump tasks in the DEM (rigid frames, implicit solver), with the models
  # trained at the analytic fidelity above, run zero-shot (sim-to-sim)
  - name: pump10-energy-dem
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: push, w_energy: 0.8, fidelity: rigid-frames,
                 solver: implicit}
    models_from: pump10-energy
    why: >
      pump10-energy in the DEM (rigid frames: the pump's frames are kinematic, the modules
      elastic spheres with friction and weak bonds), the policies trained at the analytic
      fidelity run unchanged: does the energy saving survive the contact mechanics?
    room: "yes: the rule ignores the energy cost (as at the analytic fidelity)"
    policies: [fixed, release-pulse, ppo, sac]
    recheck: true
    recheck_substeps: [32, 128]
    note: >
      No training here: the five PPO models (and two SAC models) are pump10-energy's
      (analytic, 40k / 15k env steps each), evaluated zero-shot in the DEM env. The re-checks: the converged and the slow
      relaxation programs, the relaxation env's fixed increments, and the implicit solver
      on finer loading paths (32 and 128 sub-increments per env step).
  - name: pump10-lift-energy-dem
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: lift, w_energy: 0.3, fidelity: rigid-frames,
                 solver: implicit}
    payload_per_module: 0.35
    models_from: pump10-lift-energy
    why: >
      pump10-lift-energy in the DEM (rigid frames), the policies trained at the analytic
      fidelity run unchanged.
    room: "yes: the smallest torque that carries the payload costs less energy"
    policies: [fixed, min-torque, ppo]
    recheck: true
    recheck_substeps: [32, 128]
    note: >
      No training here: the five PPO models are pump10-lift-energy's (analytic, 40k env
      steps each), evaluated zero-shot in the DEM env; re-checks as pump10-energy-dem.
  # --- and fine-tuned in the DEM: each seed's analytic model trained further on the DEM env
  - name: pump10-energy-dem-ft
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: push, w_energy: 0.8, fidelity: rigid-frames,
                 solver: implicit}
    why: >
      pump10-energy-dem with each seed's analytic policy trained further in the DEM env:
      what the contact mechanics add to the zero-shot policy.
    room: "yes: the rule ignores the energy cost"
    policies: [fixed, ppo]
    train:
      ppo: {total_timesteps: 10000, n_envs: 2, eval_every: 2500, checkpoint_every: 2500,
            seeds: 5, init_from: pump10-energy}
    recheck: true
    recheck_substeps: [32, 128]
    note: >
      PPO: each seed's pump10-energy model (analytic, 40k env steps) trained 10k env steps
      more in the DEM env (implicit solver, two env copies), its hyperparameters kept.
      Re-checks as pump10-energy-dem.
  - name: pump10-energy-dem-scratch
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.04, task: push, w_energy: 0.8, fidelity: rigid-frames,
                 solver: implicit}
    why: >
      pump10-energy-dem trained from scratch in the DEM env (the benchmark's PPO settings,
      exploration around the rule), at the budget a session affords.
    room: "yes: the rule ignores the energy cost"
    policies: [fixed, ppo]
    train:
      ppo: {total_timesteps: 40000, n_envs: 2, eval_every: 2500, checkpoint_every: 5000,
            seeds: 5}
    recheck: true
    recheck_substeps: [32, 128]
    note: >
      PPO from scratch in the DEM env (implicit solver, two env copies), 5 seeds x 40k env
      steps: the analytic pump10-energy run's budget, about 12 min per seed here.
      Re-checks as pump10-energy-dem.
  - name: square8x2-lift-energy
    env_id: catomenv/SquareActuator
    env_kwargs: {Nz: 8, Nx: 2, mu: 0.1, task: lift, w_energy: 0.3}
    payload_per_module: 0.2  # tau/r per module; the capacity before the last row deactivates: 0.23
    why: >
      The square 8x2 (48 modules) lifting 0.2 tau/r per module with an energy cost of 0.3.
    room: "yes: as on the pump, less torque carries the payload"
    policies: [fixed, random, min-torque, paper_positive_work, greedy, ppo]
    train:
      ppo: {total_timesteps: 30000}
  - name: pump10-mu0.4-lift-above-capacity
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.4, task: lift, w_energy: 0.0}
    payload_of_capacity: 1.18  # x the fixed rule's rigid-model capacity over the stroke
    why: >
      Rigid model above the wedging friction mu-bar = 0.316: the column's force under the
      paper's rule falls to 0.083 tau/r per module at the weakest point, so a payload 1.18x
      that stalls the fixed rule at 25 % of the stroke.
    room: "yes: other torque/reconnection patterns avoid the wedged configurations"
    policies: [fixed, random, greedy, ppo]
    train:
      ppo: {total_timesteps: 40000}
  - name: pump6-push-control
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 6, mu: 0.04, task: push, w_energy: 0.0}
    why: >
      Control task: push without energy cost in the rigid model. The paper's rule (+tau
      everywhere, index rule) is optimal by construction; nothing should beat it.
    room: "no: the rigid model's optimum"
    policies: [fixed, random, greedy, ppo]
    train:
      ppo: {total_timesteps: 20000}
  - name: pump4-rigid-frames-mu0.3
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 4, mu: 0.3, task: push, w_energy: 0.0, fidelity: rigid-frames,
                 solver: implicit,
                 implicit_max_depth: 1}
    why: >
      DEM with rigid frames, friction 0.3 (near mu-bar = 0.316): in the env (implicit
      solver, one sub-increment per step) and in the relaxation program the fixed rule
      locks at the straight column; a different reconnection timing avoids the lock.
    room: "yes, if the gain survives the converged program"
    policies: [fixed, release-pulse, greedy, ppo, sac]
    seeds: 1
    train:
      ppo: {total_timesteps: 100000, n_envs: 2, eval_every: 10000, checkpoint_every: 10000,
            seeds: 5, algo_kwargs: {n_steps: 128, batch_size: 128}}
      sac: {total_timesteps: 20000, eval_every: 5000, checkpoint_every: 5000, seeds: 2}
    recheck: true
    recheck_substeps: [128, 512, {n: 1, depth: 8}]
    note: >
      For the pump, rigid-frames and elastic are the same DEM model (the pump's frames are
      kinematic in the scene builder already; rigid-frames only drops kinematic-kinematic
      rows, catomenv.fidelity.rigid_frames), so their re-check rows agree bit for bit by
      construction. Env and training on the implicit solver with one halving of a failing
      sub-increment before the relaxation fallback (implicit_max_depth: 1, the solver's
      default when they were trained); PPO 5 seeds x 100k env steps. The decisive
      re-checks are the implicit solver on a finer loading path (128 and 512
      sub-increments per env step) and with the solver's current default of 8 halvings
      (n=1 depth=8): there the fixed rule passes the straight column as the rigid model
      does (41.9; below mu-bar the column cannot wedge, Appendix). The lock of the env's
      path came from a self-stress that the fallback's fast move left in the new weak
      bonds at the reconnection before it; the relaxation program leaves the same one at
      1-64x its speed (the converged and slow rows inherit it), so it is the program's,
      not the mechanism's. Trained trajectories still differ between 128 and 512 sub-increments
      by up to a few tau/r (their reconnection timing sets the branch taken at the dead
      centre).
  - name: pump10-elastic-mu0.2
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 10, mu: 0.2, task: push, w_energy: 0.0, fidelity: elastic}
    why: >
      Elastic DEM, friction 0.2: under the fixed rule the column jams at Delta H = 2r (the
      bottom modules freeze with no contact); a release pulse after each cycle recovers it.
    room: "yes, if the gain survives the converged program and the other fidelity"
    policies: [fixed, release-pulse, greedy, ppo]
    seeds: 1
    train:
      ppo: {total_timesteps: 6000, n_envs: 2, eval_every: 0, checkpoint_every: 1000,
            algo_kwargs: {n_steps: 128, batch_size: 128}}
    recheck: true
    note: >
      For the pump, rigid-frames and elastic are the same DEM model (the pump's frames are
      kinematic in the scene builder already; rigid-frames only drops kinematic-kinematic
      rows, catomenv.fidelity.rigid_frames), so their re-check rows agree bit for bit by
      construction; the informative re-checks are the converged program and the rigid
      analytic model.
  # --- single-agent tasks added by i13-tasks (multi-agent tasks follow) ---
  - name: square8x2-push-control
    env_id: catomenv/SquareActuator
    env_kwargs: {Nz: 8, Nx: 2, mu: 0.1, task: push, w_energy: 0.0}
    why: >
      Second control task: the square 8x2 pushing without energy cost in the rigid model,
      mu = 0.1 (<= 0.3, no wedging). Every module's force is non-negative at +tau and the
      highest-index reconnection keeps the most modules engaged, so the paper's rule
      maximises the force at every increment; nothing should beat it.
    room: "no: the rigid model's optimum (nothing should beat fixed at mu <= 0.3)"
    policies: [fixed, random, paper_positive_work, greedy, ppo]
    train:
      ppo: {total_timesteps: 20000}
  - name: square4x1-elastic-energy
    env_id: catomenv/SquareActuator
    env_kwargs: {Nz: 4, Nx: 1, mu: 0.1, task: push, w_energy: 0.8, fidelity: elastic}
    why: >
      The square 4x1 at elastic DEM fidelity with an energy cost of 0.8 per unit of input
      work: the paper's rule spends +tau on every module at every step, also where the
      module's local efficiency (force work / torque work) is below w_energy, so switching
      its torque off there raises the return.
    room: "yes: the rule ignores the energy cost, if the gain survives the re-check"
    policies: [fixed, random, paper_positive_work, elastic_positive_work, greedy, ppo]
    seeds: 1
    train:
      ppo: {total_timesteps: 20000, n_envs: 2, eval_every: 2500, checkpoint_every: 5000,
            seeds: 5, algo_kwargs: {n_steps: 128, batch_size: 128}}
    recheck: true
    note: >
      DEM: one deterministic episode per scripted policy (random: one seed). The shipped
      paper_positive_work schedule (no torque at phase >= 0.75) never fires here: the DEM
      modules' phase peaks at 0.74 under load; elastic_positive_work switches at 0.6. The
      one-step greedy look-ahead loses to the fixed rule (it collapses at half stroke): the
      energy saved by a torque switched off shows in one step, the force lost only later.
      PPO: 5 seeds x 20k env steps, what a session affords here (the elastic square runs
      the relaxation program: it is above the implicit solver's 96-DOF cap). The
      re-check re-runs the trajectories with the converged program and at rigid-frames /
      analytic fidelity.
  - name: pump4-rigid-frames-mu0.3-lift
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 4, mu: 0.3, task: lift, w_energy: 0.0, fidelity: rigid-frames,
                 solver: implicit,
                 implicit_max_depth: 1}
    why: >
      The DEM pump lift above mu = 0.2: rigid frames, friction 0.3 (near mu-bar = 0.316),
      lifting the env's default payload (0.8 x the rigid model's capacity of the paper's
      rule over the stroke). In the env (implicit solver, one sub-increment per step) the
      fixed rule locks at the straight column and stalls the lift.
    room: "yes, if the gain survives the converged program and the rigid model"
    policies: [fixed, release-pulse, min-torque, greedy, ppo, sac]
    seeds: 1
    train:
      ppo: {total_timesteps: 100000, n_envs: 2, eval_every: 10000, checkpoint_every: 10000,
            seeds: 5, algo_kwargs: {n_steps: 128, batch_size: 128}}
      sac: {total_timesteps: 20000, eval_every: 5000, checkpoint_every: 5000, seeds: 2}
    recheck: true
    recheck_substeps: [128, 512, {n: 1, depth: 8}]
    note: >
      For the pump, rigid-frames and elastic are the same DEM model (the pump's frames are
      kinematic in the scene builder already), so their re-check rows agree bit for bit by
      construction. Env and training on the implicit solver with implicit_max_depth: 1 (as
      pump4-rigid-frames-mu0.3); PPO 5 seeds x 100k env steps. min-torque and the one-step
      greedy look-ahead follow the fixed rule into the env's lock. On a finer loading path
      (the implicit solver with 128 and 512 sub-increments per env step) and with the
      solver's current 8 halvings (n=1 depth=8) the fixed rule does not lock and lifts the whole stroke (the largest
      return the task has), as do the five PPO seeds: the lock, and the room it left, was
      the coarse path's.
  # --- multi-agent (PettingZoo parallel view): one agent per active catom, local
  # observations (its module row, the globals, its position in the module order), one
  # parameter-shared PPO policy; evaluated in the Gymnasium env, so the return is the shared
  # reward summed over the episode, comparable with every single-agent row
  - name: pump6-energy-multiagent
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 6, mu: 0.04, task: push, w_energy: 0.8}
    multiagent: true
    why: >
      Multi-agent pump Nz = 6 (6 agents), push with an energy cost of 0.8: as on
      pump10-energy, the paper's rule spends +tau on every module also where its local
      efficiency is below w_energy; whether to spend torque is a per-module decision a
      module can take from its own row (phase, contact force) and the globals.
    room: "yes: the rule ignores the energy cost (greedy 8.40 vs fixed 5.63)"
    policies: [fixed, random, greedy, ppo]
    seeds: 5
    train:
      # env (scene) steps; SB3 sees n_agents rows per env step
      ppo: {total_timesteps: 40000, n_envs: 2, eval_every: 2000, checkpoint_every: 10000,
            algo_kwargs: {n_steps: 128, batch_size: 256}}
  - name: pump6-energy-multiagent-dem
    env_id: catomenv/PumpActuator
    env_kwargs: {Nz: 6, mu: 0.04, task: push, w_energy: 0.8, fidelity: rigid-frames,
                 solver: implicit}
    multiagent: true
    models_from: pump6-energy-multiagent
    why: >
      pump6-energy-multiagent in the DEM (rigid frames, implicit solver): the shared
      per-module policy trained at the analytic fidelity, run unchanged on every module.
    room: "yes: the rule ignores the energy cost"
    policies: [fixed, ppo]
    seeds: 5
    recheck: true
    recheck_substeps: [32, 128]
    note: >
      No training here: the five shared PPO models are pump6-energy-multiagent's
      (analytic, 40k env steps each), evaluated zero-shot in the DEM env; re-checks as
      pump10-energy-dem.
  - name: square4x1-energy-multiagent
    env_id: catomenv/SquareActuator
    env_kwargs: {Nz: 4, Nx: 1, mu: 0.1, task: push, w_energy: 0.8}
    multiagent: true
    why: >
      Multi-agent square 4x1 (8 agents), push with an energy cost of 0.8. In the rigid
      model almost every active module's work is worth its cost here: the one-step greedy
      look-ahead gains 1.5 % over the fixed rule, so this is a near-control task.
    room: "little: greedy 8.64 vs fixed 8.51; a shared policy should match the rule"
    policies: [fixed, random, greedy, ppo]
    seeds: 5
    train:
      # env (scene) steps; SB3 sees n_agents rows per env step
      ppo: {total_timesteps: 40000, n_envs: 2, eval_every: 2000, checkpoint_every: 10000,
            algo_kwargs: {n_steps: 128, batch_size: 256}}
