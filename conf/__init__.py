"""Hydra configs of benchbench: config.yaml and the experiment presets (installed as benchbench_conf)."""
