# SLURM clusters (optional extra: `uv sync --extra slurm`, i.e. hydra-submitit-launcher):
# `python -m pipeline.stages.train -m +sweep=regulariser hydra/launcher=slurm hydra.launcher.partition=<p>`.
# One array task per job; every job trains its seeds on `workers` processes, so ask for as
# many CPUs (the default workers=2). Fields: hydra_plugins.hydra_submitit_launcher.config.SlurmQueueConf.
defaults:
  - submitit_slurm

timeout_min: 120          # a full-size cart-pole job (20 runs x 200 updates) takes minutes
cpus_per_task: 2          # = workers
mem_gb: 4
tasks_per_node: 1
nodes: 1
partition: null           # set hydra.launcher.partition=<name> (or account/qos) for your cluster
array_parallelism: 64     # jobs of one sweep running at the same time
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
setup: []                 # shell lines run before each job, e.g. ["source .venv/bin/activate"]
