# A variant of the paper's fixed schedule (Sec. 3.2-3.3) for catomenv.baselines.RuleSchedule.
# For mechanism M-I (square actuator, M-I primitive) in the rigid model only (not the pump,
# whose phase is another angle; the DEM square's modules never reach the threshold).
# Every module rolls at +tau with the highest-index reconnection rule, except close to the
# alignment point of M-I (normalised phase alpha/(pi/3) >= 0.75, group 2 of Eq. (3)), where
# its local efficiency f_I(h, mu)/f_I(h, 0) falls below 0.735 at mu = 0.1: there the torque
# is switched off, so it acts only where it does net positive work for the design energy
# weight catomenv.baselines.POSITIVE_WORK_W_ENERGY.
name: paper-positive-work
description: paper's rule, no torque near the M-I alignment point (phase >= 0.75)
rules:
  - when: {status: [engaged, idle], phase: [0.75, 1.01]}
    torque: 0.0
    reconnect: index
  - torque: 1.0
    reconnect: index
