"""Learning skills without a reward: environments, priors, SAC, DIAYN, checkpoints.

The Gymnasium environments here are built on ``planner``'s world (road, vehicle
model, traffic, collision test); the priors are stochastic policies a user
already trusts; SAC and DIAYN learn skills shaped by them; a checkpoint exports
the learned policy, and ``skills.adapter`` turns it into planner primitives.
Importing this package registers the environments with Gymnasium.
"""

from skills import envs as _envs  # noqa: F401  (registers the environments)
