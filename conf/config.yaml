# benchbench: one run = dataset × corruption × [roi] × detector × [refiner] × backend × tracker.
# Every plugin's defaults live in its own Config dataclass (stored in Hydra's ConfigStore);
# a YAML file in conf/<axis>/ with the same name would override them.
defaults:
  - benchbench_schema
  - dataset: synthetic_stills
  - corruption: none
  - roi: ground_truth
  - detector: lightpointnet_skip
  - refiner: patch
  - backend: pytorch
  - tracker: rule_engine
  - _self_
  # conf/pipeline/: a whole pipeline by one name (pipeline=paper: the paper's LightPointNet without a refiner)
  - pipeline: null
  # presets in conf/experiment/ (fig9, fig13, tab4, tab5): python -m benchbench -m experiment=fig9
  - experiment: null

seed: 0
force: false

# Run folders end in the launching process's id (python -m benchbench sets BENCHBENCH_RUN_ID), so two
# runs or sweeps started in the same second never share a folder; sweep workers inherit the id.
hydra:
  run:
    dir: ${output.dir}/runs/${now:%Y-%m-%d_%H-%M-%S}_${detector.name}_${tracker.name}_${corruption.name}_p${oc.env:BENCHBENCH_RUN_ID,0}
  sweep:
    dir: ${output.dir}/runs/${now:%Y-%m-%d_%H-%M-%S}_sweep_p${oc.env:BENCHBENCH_RUN_ID,0}
    subdir: ${hydra.job.num}_${detector.name}_${tracker.name}_${corruption.name}
  job:
    name: benchbench
    chdir: false
  # the run's lines (its summary) go to the console as printed and into <run folder>/benchbench.log
  job_logging:
    formatters:
      plain:
        format: '%(message)s'
    handlers:
      console:
        formatter: plain
        stream: ext://sys.stdout
  callbacks:
    sweep_progress:
      _target_: benchbench.run.sweep.SweepProgress
