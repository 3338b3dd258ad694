"""DDPG for the paper's ego and social policies (torch; layer L3).

- ``ssw.rl.networks``: actor / critic (conv over o_m, goal joined after the conv), ``NetConfig``
- ``ssw.rl.buffer``: frame-level replay buffer (each laser frame stored once)
- ``ssw.rl.noise``: Gaussian / OU exploration noise with decay
- ``ssw.rl.ddpg``: the update (target networks, soft updates), ``DDPGConfig``
- ``ssw.rl.checkpoint``: atomic save / strict load (``CheckpointError``)
- ``ssw.rl.config``: the typed ``TrainConfig`` (TOML + ``--set`` overrides)
- ``ssw.rl.trainer``: the training loop ``train(cfg, run_dir, resume=...)``
- ``ssw.rl.model_card``: policy export + model card (JSON + learning-curve PNG)

Modules are imported on use (``import ssw.rl`` alone imports nothing heavy).
"""
