"""Gymnasium and PettingZoo environments of catom actuators (see catomenv.envs.core)."""
