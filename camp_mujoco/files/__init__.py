"""File helpers at the bottom of the package: atomic writes and output-path checks
(`camp_mujoco.files.atomic`), .npz header checks before loading (`camp_mujoco.files.npz`).
They import nothing else of camp_mujoco, so every layer may use them."""
