# Run notes of the JSON files in this folder: the command that wrote each one and the
# context written down when it was committed (the JSONs themselves do not record it).
# docs/_scripts/docgen.py quotes these on the Performance page; a field not known is left
# out (the page then says "not recorded"). Results are never typed here: only in the JSON.
# All runs: the project's shared 2-core x86-64 machine.
bench/dem-main-1690-a.json: &dem1690
  command: catomenv bench dem --out DIR
  date: 2026-12-17 02:25-02:33 UTC
  commit: be09dc5 (a copy of its catomenv/, imported under another name)
  machine: shared 2-core machine, load 5-7 (wall ≈ 2x CPU time; compare CPU columns)
bench/dem-main-1690-b.json: *dem1690
bench/dem-new-1690-a.json: &dem1690new
  command: catomenv bench dem --out DIR
  date: 2026-12-17 02:25-02:33 UTC
  commit: the contact-kernel branch after be09dc5 (groups' arrays passed one by one)
  machine: shared 2-core machine, load 5-7 (wall ≈ 2x CPU time; compare CPU columns)
bench/dem-new-1690-b.json: *dem1690new
bench/dem-main-1e5.json:
  <<: *dem1690
  command: catomenv bench dem --nx 46 --ny 46 --nz 46 --steps 100 --out DIR
bench/dem-new-1e5.json:
  <<: *dem1690new
  command: catomenv bench dem --nx 46 --ny 46 --nz 46 --steps 100 --out DIR
bench/dem-small-main.json:
  <<: *dem1690
  command: catomenv bench dem --small --out DIR
bench/dem-small-new.json:
  <<: *dem1690new
  command: catomenv bench dem --small --out DIR
bench/configs.json:
  command: catomenv bench configs --reconcile 3 --solvers relax,implicit --out DIR
  date: 2026-12-25 13:13-13:33 UTC
  commit: 8559f1e with the --solvers option (uncommitted; the solvers themselves as 8559f1e)
  machine: >-
    shared 2-core machine, load 2-3 (a DEM transfer check and, from 13:24, a PPO training
    beside it; compare the CPU columns, and the two solvers within one row)
bench/env-dem-vector.json:
  command: >-
    catomenv bench env --scenes pump-4,square-4x1 --fidelity rigid-frames,elastic --steps 100
    --vec-steps 10 --num-envs 16 --dem-steps 20 --dem-num-envs 64 --dem-vec-steps 3
  date: 2026-12-17 05:16 UTC
  commit: acd30a9
  machine: 2-core machine, load 0.9-1.4, no other job
bench/multiagent.json:
  command: python -m agents.bench_multiagent --rounds 2 --no-ppo
  date: 2026-12-17 05:18 UTC
  commit: acd30a9
bench/env-analytic.json:
  command: >-
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 catomenv bench env --scenes square-8x2,pump-10,primitive
    --fidelity analytic --out DIR
  date: 2026-12-25 05:46 UTC
  commit: 8f94020
  machine: shared 2-core machine, load 1.7-2.0; one Numba thread (the vector env serial)
bench/solver.json:
  command: >-
    catomenv bench solver --scenes pump-4,pump-10,square-4x1,square-8x2
    --fidelity rigid-frames,elastic --steps 32 --reference --out DIR
  date: 2026-12-25 08:40-09:05 UTC
  commit: 7b5e556 (its solver; the JSON records the commit checked out when the run ended)
  machine: shared 2-core machine, load 4-6 (two RL trainings and a test run beside it; CPU time per step, compare the two solvers' columns of one row)
  pump rows: >-
    re-run 2026-12-25 11:50-11:58 UTC with implicit_max_depth = 8 (uncommitted tree on
    e3427c9), catomenv bench solver --scenes pump-4,pump-10 --fidelity rigid-frames, then
    --fidelity elastic, --steps 32 --reference; load about 3 (an RL re-check and a
    training beside it); the square rigid-frames rows re-run the same way at 12:00 UTC
    (--scenes square-4x1,square-8x2 --fidelity rigid-frames); the square elastic rows
    (the relaxation program, above the implicit solver's 96-DOF cap) are the 08:40 run's
bench/ppo-dem-solver.json:
  command: >-
    python -m agents.ppo_throughput --steps 3072 --workers 0, then --steps 2048 --workers 2
    (rows merged into one file)
  date: 2026-12-25 09:40 and 09:47 UTC
  commit: 7b5e556 (with the merge of the first-run branch, results unchanged)
  machine: shared 2-core machine; workers 0 with a PPO training on the other core, workers 2 during a CI install (wall time of model.learn)
bench/env-dem-solver.json:
  command: >-
    catomenv bench env --scenes pump-4,square-4x1 --fidelity rigid-frames,elastic
    --dem-modes quasi_static --dem-solvers relax,implicit --dem-steps 20 --dem-num-envs 8
    --dem-vec-steps 3 --out DIR
  date: 2026-12-25 07:00 UTC
  commit: dab8afa
  machine: shared 2-core machine, load 2.2
bench/ppo-dem-solver-pump10.json:
  command: python -m agents.ppo_throughput --task pump10-energy-dem-ft --steps 2048 --workers 0
  date: 2026-12-25 11:53 UTC
  commit: f004b94 (implicit_max_depth = 8, the env default)
  machine: shared 2-core machine, load about 2 (a helper's training beside it)
bench/ppo-dem-solver-rllib.json:
  command: >-
    python -m agents.ppo_throughput --engine rllib --workers 0,2 --steps 1024
    --json docs/bench/ppo-dem-solver-rllib.json
  date: 2026-12-25 13:47-13:51 UTC
  commit: 8559f1e with --engine rllib (uncommitted)
  machine: >-
    shared 2-core machine, load 3.5-3.8 (two PPO trainings beside it: compare the two
    solvers of one runner count; wall time of algo.train(), sampling and updates)
