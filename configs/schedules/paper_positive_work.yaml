# A variant of the paper's fixed schedule (Sec. 3.2-3.3) for catomenv.baselines.RuleSchedule.
# Every module rolls at +tau with the highest-index reconnection rule, except close to the
# alignment point of mechanism M-I (normalised phase alpha/(pi/3) >= 0.75, group 2 of
# Eq. (3)), where its local efficiency f_I(h, mu)/f_I(h, 0) drops below ~0.75 at mu = 0.1:
# there the torque is switched off, so the torque acts only where it does net positive
# work for an energy weight w_energy of about 0.75.
name: paper-positive-work
description: paper's rule, no torque near the M-I alignment point (phase >= 0.75)
rules:
  - when: {status: [engaged, idle], phase: [0.75, 1.01]}
    torque: 0.0
    reconnect: index
  - torque: 1.0
    reconnect: index
