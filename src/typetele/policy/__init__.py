"""Imitation policies from the recorded demonstrations: iDP3 (Improved 3D Diffusion Policy).

The policy sees ``n_obs_steps`` point clouds (xyz, world frame) and proprioceptive
states and predicts ``horizon`` future actions (the 44 wrist-pose and hand-joint
targets of :mod:`typetele.record.frame`) by DDIM denoising, of which the first
``n_action_steps`` are executed. Modules:

* :mod:`~typetele.policy.config`: the frozen configuration and its presets (``ci``, ``cpu``, ``paper``);
* :mod:`~typetele.policy.encoder`, :mod:`~typetele.policy.unet`, :mod:`~typetele.policy.ddim`,
  :mod:`~typetele.policy.normalizer`, :mod:`~typetele.policy.ema`: the parts;
* :mod:`~typetele.policy.model`: the policy, :mod:`~typetele.policy.dataset`: windows of a store;
* :mod:`~typetele.policy.train`, :mod:`~typetele.policy.checkpoint`: training (one process or DDP)
  and safetensors checkpoints; :mod:`~typetele.policy.rollout`: closed-loop runs in the simulator;
  :mod:`~typetele.policy.bench`: the paper's Table 2.

``torch`` is imported only inside those modules: importing this package is cheap.
"""

from __future__ import annotations

from typetele.policy.errors import PolicyError

__all__ = ["PolicyError"]
