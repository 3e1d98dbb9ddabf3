"""Drivers: a policy name -> an object with reset(route, seed) and act(obs) -> command.

registry.make_driver builds any of config.POLICIES; baselines (idm, fsm-ttc), classical (the
rule-based five-stage stack), learned (gat-hrl, hrl-mlp, gat-hrl-noaeb, flat-sac)."""
