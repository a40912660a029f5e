# A variant of the paper's fixed schedule (Sec. 3.2-3.3) for catomenv.baselines.RuleSchedule,
# for the square actuator at DEM fidelity (elastic / rigid-frames) with an energy cost.
# Every module rolls at +tau with the highest-index reconnection rule, except late in its
# roll (normalised phase alpha/(pi/3) >= 0.6), where its local efficiency (force work per
# unit of torque work) falls below the energy weight w_energy = 0.8: there its torque is
# switched off. paper_positive_work.yaml switches at 0.75, which the DEM square's modules
# never reach under load (their phase peaks at 0.74 on the square 4x1, mu = 0.1); 0.6 is
# the best of the thresholds 0.3 / 0.4 / 0.5 / 0.6 / 0.75 tried on
# rl_benchmark.yaml's square4x1-elastic-energy (0.5 is within 1.3 %, 0.4 collapses).
name: elastic-positive-work
description: paper's rule, no torque late in the roll (phase >= 0.6), for the DEM square
rules:
  - when: {phase: [0.6, 1.01]}
    torque: 0.0
    reconnect: index
  - torque: 1.0
    reconnect: index
