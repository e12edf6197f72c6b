# The pipeline: `dvc repro` regenerates every figure and metric from nothing.
# Each stage is a Hydra app reading params.yaml (--config-dir . --config-name params), with
# Hydra's own run directory and logs switched off; its params: list names exactly the keys it reads.
vars:
  - app: >-
      --config-dir . --config-name params hydra.run.dir=. hydra.output_subdir=null
      hydra/job_logging=disabled hydra/hydra_logging=disabled

stages:
  demonstrate:
    foreach: [cartpole, robot]
    do:
      cmd: python -m pipeline.demonstrate ${app} exp=${item}
      deps:
        - pipeline/demonstrate.py
        - pipeline/robot.py
        - pipeline/app.py
        - pipeline/config.py
        - zpolicy
      params:
        - seed
        - ${item}.plant
        - ${item}.demo
      outs:
        - data/${item}/demo.npz
        - data/${item}/demo.json

  imitate:
    foreach: [cartpole, robot]
    do:
      cmd: python -m pipeline.imitate ${app} exp=${item}
      deps:
        - data/${item}/demo.npz
        - pipeline/imitate.py
        - pipeline/robot.py
        - pipeline/app.py
        - pipeline/config.py
        - zpolicy
      params:
        - seed
        - ${item}.plant
        - ${item}.policy
        - ${item}.imitate
        - ${item}.train.start
        - ${item}.learner.horizon
      outs:
        - data/${item}/initial.json

  train:
    foreach:
      cartpole-reg: {experiment: cartpole, variant: reg}
      cartpole-unreg: {experiment: cartpole, variant: unreg}
      robot-enac: {experiment: robot, variant: enac}
    do:
      cmd: python -m pipeline.train ${app} exp=${item.experiment} variant=${item.variant}
      deps:
        - data/${item.experiment}/initial.json
        - pipeline/train.py
        - pipeline/app.py
        - pipeline/config.py
        - zpolicy
      params:
        - seed
        - workers
        - ${item.experiment}.plant
        - ${item.experiment}.policy
        - ${item.experiment}.learner
        - ${item.experiment}.train
      outs:
        - data/${item.experiment}/train/${item.variant}

  anchor:
    cmd: python -m pipeline.anchor ${app}
    deps:
      - pipeline/anchor.py
      - pipeline/app.py
      - pipeline/config.py
      - zpolicy
    params:
      - cartpole.plant
      - cartpole.anchor
      - cartpole.train.start
      - cartpole.learner.horizon
    outs:
      - data/cartpole/anchor.json

  generalise:
    cmd: python -m pipeline.generalise ${app}
    deps:
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - pipeline/generalise.py
      - pipeline/app.py
      - pipeline/config.py
      - zpolicy
    params:
      - cartpole.plant
      - cartpole.policy
      - cartpole.generalise
      - cartpole.train.variants
    outs:
      - data/cartpole/generalise.json

  evaluate:
    cmd: python -m pipeline.evaluate ${app}
    deps:
      - data/robot/train/enac
      - pipeline/evaluate.py
      - pipeline/robot.py
      - pipeline/app.py
      - pipeline/config.py
      - zpolicy
    params:
      - seed
      - robot.plant
      - robot.policy
      - robot.learner.horizon
      - robot.train.start
      - robot.evaluate
    outs:
      - data/robot/evaluate.json

  fig3:
    # Figure 3 and the cart-pole metrics
    cmd: python -m pipeline.render ${app} exp=cartpole
    deps:
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - data/cartpole/generalise.json
      - data/cartpole/anchor.json
      - data/cartpole/initial.json
      - data/cartpole/demo.json
      - pipeline/render.py
      - pipeline/app.py
      - pipeline/config.py
    params:
      - cartpole.learner
    outs:
      - reports/figures/fig3.png:
          cache: false
      - reports/plots/fig3.csv:
          cache: false
    metrics:
      - reports/metrics/cartpole.json:
          cache: false

  fig4_5:
    # Figures 4 and 5 and the robot metrics
    cmd: python -m pipeline.render ${app} exp=robot
    deps:
      - data/robot/train/enac
      - data/robot/evaluate.json
      - data/robot/demo.npz
      - data/robot/demo.json
      - data/robot/initial.json
      - pipeline/render.py
      - pipeline/robot.py
      - pipeline/app.py
      - pipeline/config.py
    params:
      - robot.learner
    outs:
      - reports/figures/fig4.png:
          cache: false
      - reports/plots/fig4.csv:
          cache: false
      - reports/figures/fig5.png:
          cache: false
      - reports/plots/fig5.csv:
          cache: false
    metrics:
      - reports/metrics/robot.json:
          cache: false

  report:
    cmd: python -m pipeline.report ${app}
    deps:
      - reports/metrics/cartpole.json
      - reports/metrics/robot.json
      - reports/figures/fig3.png
      - reports/figures/fig4.png
      - reports/figures/fig5.png
      - data/cartpole/demo.json
      - data/cartpole/initial.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - data/cartpole/generalise.json
      - data/robot/demo.json
      - data/robot/initial.json
      - data/robot/train/enac
      - data/robot/evaluate.json
      - reports/sweeps/regulariser/table.csv
      - reports/sweeps/regulariser/table.md
      - reports/sweeps/regulariser/figure.png
      - pipeline/report.py
      - pipeline/app.py
      - pipeline/config.py
    params:
      - seed
      - workers
      - cartpole
      - robot
    outs:
      - reports/REPORT.md:
          cache: false

plots:
  - reports/plots/fig5.csv:
      x: update
      y: [mean, min, max]
      title: "Fig. 5: reward history of the ball interception"
      x_label: parameter update
      y_label: mean trial reward
  - reports/plots/fig4.csv:
      x: distance
      y: speed
      template: scatter
      title: "Fig. 4: commanded speed against estimated ball distance"
  - reports/plots/fig3.csv:
      x: update
      y: [reg_mean, unreg_mean, lqr_anchor]
      title: "Fig. 3: reward improvement with and without the regularisation term"
      x_label: parameter update
      y_label: reward
