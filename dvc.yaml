# The pipeline: `dvc repro` regenerates every figure and metric from nothing.
# Each stage is a Hydra app reading params.yaml (--config-dir . --config-name params), with
# Hydra's run directory switched off; its folders come from here and only here (in_dir=, out_dir=).
# Its deps: are exactly the files of zpolicy/ and pipeline/ it imports (at run time, lazy imports
# included) and opens (the MJCF files), plus its data inputs; its params: exactly the keys it
# reads. tests/test_dvc_deps.py records both in a smoke `dvc repro` and holds this file to them,
# so a change reruns exactly the stages it can affect, and a new module reruns none; when that
# test fails after a change of imports, it prints each stage's missing and extra deps. A plant is
# a package (zpolicy/plants/<plant>/: its code and MJCF), so that a foreach item names it in one
# entry. Wall times go to logs/timings/ (no stage's dependency, not hashed by DVC; `make timings`).
# Every command runs ${python}, the project's interpreter "$DVC_ROOT"/.venv/bin/python, never a
# `python` looked up on the caller's PATH: `.venv/bin/dvc repro` works without an activated
# environment (the Makefile always creates .venv/ at the repository root). DVC sets DVC_ROOT for
# every stage command to that root, also for `dvc exp run --temp` and queued experiments, whose
# stages run in a copy under .dvc/tmp/exps/ that has no .venv/ (a relative .venv/bin/python fails
# there); the shell expands it, so dvc.lock records the same command on every machine. The stages
# pin their numerical environment themselves (pipeline/core/numerics.py), whatever the caller's shell.
vars:
  - python: '"$DVC_ROOT"/.venv/bin/python'
  - app: >-
      --config-dir . --config-name params hydra.run.dir=. hydra.output_subdir=null
      hydra/job_logging=stdout hydra/hydra_logging=disabled timings=logs/timings

stages:
  demonstrate:
    foreach: ${modules}   # the experiments with a module of their own, each with its plant's package (zpolicy/plants/<plant>/)
    do:
      cmd: ${python} -m pipeline.demonstrate ${app} exp=${key} out_dir=data/${key}
      deps:
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/demonstrate.py
        - pipeline/experiments/${key}.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/reporting/metrics.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/${item.plant}
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.demo
        - ${key}.train.start    # the robot's demonstration starts there (the cart-pole's at demo.start)
      outs:
        - data/${key}/demo.npz
        - data/${key}/demo.json

  imitate:
    foreach: ${modules}   # the experiments with a module of their own, each with its plant's package (zpolicy/plants/<plant>/)
    do:
      cmd: ${python} -m pipeline.imitate ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}
      deps:
        - data/${key}/demo.npz
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/${key}.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/imitate.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/reporting/metrics.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/${item.plant}
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.imitate
        - ${key}.train.start
      outs:
        - data/${key}/initial.json

  train:
    foreach: ${trained}   # every learner of those: {experiment, variant, plant} (robot-no_line_search: the paper's 14 x 5)
    do:
      cmd: >-
        ${python} -m pipeline.train ${app} exp=${item.experiment} variant=${item.variant}
        in_dir=data/${item.experiment} out_dir=data/${item.experiment}/train/${item.variant}
      deps:
        - data/${item.experiment}/initial.json
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/${item.experiment}.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/reporting/metrics.py
        - pipeline/core/numerics.py
        - pipeline/train.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/${item.plant}
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/policy_file.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - workers
        - ${item.experiment}.plant
        - ${item.experiment}.policy
        - ${item.experiment}.learners.${item.variant}
        - ${item.experiment}.train
      outs:
        - data/${item.experiment}/train/${item.variant}

  anchor:
    cmd: ${python} -m pipeline.anchor ${app} exp=cartpole out_dir=data/cartpole
    deps:
      - pipeline/__init__.py
      - pipeline/anchor.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - cartpole.plant
      - cartpole.anchor
      - cartpole.train.start
    outs:
      - data/cartpole/anchor.json

  generalise:
    cmd: ${python} -m pipeline.generalise ${app} exp=cartpole in_dir=data/cartpole out_dir=data/cartpole
    deps:
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/generalise.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - policy_file     # a policy file tested instead of the learners (null under DVC by default)
      - cartpole.plant
      - cartpole.policy
      - cartpole.generalise
    outs:
      - data/cartpole/generalise.json

  evaluate:
    # before and after learning, under the plant's capture rule and robot.evaluate.rules, and the keep test
    foreach: ${evaluated}   # every learner of those with an evaluate section
    do:
      cmd: >-
        ${python} -m pipeline.evaluate ${app} exp=${item.experiment} variant=${item.variant} in_dir=data/${item.experiment}
        out_dir=data/${item.experiment}/evaluate/${item.variant}
      deps:
        - data/${item.experiment}/train/${item.variant}
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/evaluate.py
        - pipeline/experiments/${item.experiment}.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/reporting/metrics.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/${item.plant}
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - policy_file
        - ${item.experiment}.plant
        - ${item.experiment}.policy
        - ${item.experiment}.train.start
        - ${item.experiment}.evaluate
      outs:
        - data/${item.experiment}/evaluate/${item.variant}/evaluate.json

  analyse:
    # control analysis of the cart-pole policies: closed-loop poles, margins, sensitivity, region of attraction
    cmd: ${python} -m pipeline.analyse ${app} exp=cartpole in_dir=data/cartpole out_dir=data/cartpole
    deps:
      - data/cartpole/initial.json
      - data/cartpole/anchor.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - pipeline/__init__.py
      - pipeline/analyse.py
      - pipeline/reporting/analysis.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - cartpole.plant
      - cartpole.policy
      - seed
      - cartpole.learners     # their horizons
      - cartpole.train.start
      - cartpole.analyse
    outs:
      - data/cartpole/analysis.json
      - data/cartpole/analysis.npz

  fig_analysis:
    # the control analysis's figures and metrics
    cmd: ${python} -m pipeline.render_analysis ${app} exp=cartpole in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/analysis.json
      - data/cartpole/analysis.npz
      - data/cartpole/initial.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/reporting/figures.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - pipeline/render_analysis.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - cartpole.plant
      - cartpole.policy
      - cartpole.generalise
    outs:
      - reports/figures/analysis_spectral_radius.png:
          cache: false
      - reports/figures/analysis_poles.png:
          cache: false
      - reports/figures/analysis_bode.png:
          cache: false
      - reports/figures/analysis_roa.png:
          cache: false
    metrics:
      - reports/metrics/analysis.json:
          cache: false

  references:
    # the LQR anchor, the best static full-state gain and the learned runs: return, generalisation, robustness
    cmd: ${python} -m pipeline.references ${app} exp=cartpole variant=reg in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/train/reg
      - data/cartpole/generalise.json
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - pipeline/references.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/references.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - cartpole.plant
      - cartpole.policy
      - cartpole.train.start
      - cartpole.anchor
      - cartpole.generalise
      - cartpole.references
    metrics:
      - reports/metrics/references.json:
          cache: false

  media_cartpole:
    # clips: the imitation beside the best regularised run, and the worst unregularised run
    cmd: ${python} -m pipeline.media ${app} exp=cartpole in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/initial.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/media.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/cartpole/cartpole.xml
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/render.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - cartpole.plant
      - cartpole.policy
      - cartpole.train.start
    outs:
      - reports/media/cartpole_reg.gif:
          cache: false
      - reports/media/cartpole_reg.mp4:
          cache: false
      - reports/media/cartpole_unreg.gif:
          cache: false
      - reports/media/cartpole_unreg.mp4:
          cache: false

  media_robot:
    # a clip: the imitation beside the best seed's optimised interception
    cmd: ${python} -m pipeline.media ${app} exp=robot variant=enac in_dir=data/robot out_dir=reports
    deps:
      - data/robot/initial.json
      - data/robot/train/enac
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/robot.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/media.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/ball_interception/__init__.py
      - zpolicy/plants/ball_interception/ball_interception.xml
      - zpolicy/plants/ball_interception/model.py
      - zpolicy/plants/base.py
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/render.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - robot.plant
      - robot.policy
      - robot.train.start
    outs:
      - reports/media/robot.gif:
          cache: false
      - reports/media/robot.mp4:
          cache: false

  fig3:
    # Figure 3 and the cart-pole metrics
    cmd: ${python} -m pipeline.render ${app} exp=cartpole in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - data/cartpole/generalise.json
      - data/cartpole/anchor.json
      - data/cartpole/initial.json
      - data/cartpole/demo.json
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/reporting/efficiency.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/reporting/figures.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - pipeline/render.py
      - pipeline/reporting/stats.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - cartpole.learners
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
    cmd: ${python} -m pipeline.render ${app} exp=robot in_dir=data/robot out_dir=reports
    deps:
      - data/robot/train/enac
      - data/robot/train/no_line_search
      - data/robot/evaluate/enac/evaluate.json
      - data/robot/evaluate/no_line_search/evaluate.json
      - data/robot/demo.npz
      - data/robot/demo.json
      - data/robot/initial.json
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/robot.py
      - pipeline/reporting/figures.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - pipeline/render.py
      - pipeline/reporting/stats.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/ball_interception/__init__.py
      - zpolicy/plants/ball_interception/ball_interception.xml
      - zpolicy/plants/ball_interception/model.py
      - zpolicy/plants/base.py
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - robot.plant
      - robot.learners
      - robot.evaluate
    outs:
      - reports/figures/fig4.png:
          cache: false
      - reports/figures/fig4_time.png:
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
    cmd: ${python} -m pipeline.report ${app} in_dir=reports out_dir=reports
    deps:
      - reports/metrics/cartpole.json
      - reports/metrics/robot.json
      - reports/metrics/analysis.json
      - reports/metrics/references.json
      - reports/metrics/gym.json
      - reports/metrics/models.json
      - reports/metrics/model_references.json
      - reports/media              # every experiment's clips (stages media_*), each named in the report
      - reports/figures            # every experiment's figures (stages fig3, fig4_5, fig_analysis, render_model)
      - reports/studies           # committed by `make studies`, never run by dvc repro
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/reporting/efficiency.py
      - pipeline/experiments/__init__.py
      - pipeline/experiments/base.py
      - pipeline/experiments/cartpole.py
      - pipeline/experiments/robot.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/reporting/metrics.py
      - pipeline/core/numerics.py
      - pipeline/report.py
      - pipeline/reporting/__init__.py
      - pipeline/reporting/sections/configured.py
      - pipeline/reporting/sections/paper.py
      - pipeline/reporting/sections/studies.py
      - pipeline/tools/robust.py
      - pipeline/reporting/stats.py
      - pipeline/tools/sweeps/__init__.py
      - pipeline/tools/sweeps/discover.py
      - pipeline/tools/sweeps/study.py
      - pipeline/tools/sweeps/tables.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/analysis_linear.py
      - zpolicy/analysis_margins.py
      - zpolicy/certify.py
      - zpolicy/controllers.py
      - zpolicy/demonstrators.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/history.py
      - zpolicy/imitation.py
      - zpolicy/learn.py
      - zpolicy/learner_config.py
      - zpolicy/lifeline.py
      - zpolicy/linearise.py
      - zpolicy/parallel.py
      - zpolicy/plants/__init__.py
      - zpolicy/plants/ball_interception/__init__.py
      - zpolicy/plants/ball_interception/ball_interception.xml
      - zpolicy/plants/ball_interception/model.py
      - zpolicy/plants/base.py
      - zpolicy/plants/cartpole/__init__.py
      - zpolicy/plants/model.py
      - zpolicy/plants/model_params.py
      - zpolicy/policy.py
      - zpolicy/rollout.py
      - zpolicy/step_rules.py
      - zpolicy/streams.py
    params:
      - seed
      - workers
      - profile
      - cartpole
      - robot
    outs:
      - reports/REPORT.md:
          cache: false

  # The configured experiments (conf/experiment/<name>.yaml, no module of their own; the keys of
  # `configured` in params.yaml, which each adds from its own defaults list): each stage group runs over them. Their MJCF files come from installed
  # packages (gymnasium's assets, pinned by uv.lock) and are not DVC deps.
  demonstrate_model:
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.demonstrate ${app} exp=${key} out_dir=data/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/demonstrate.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.demo
      outs:
        - data/${key}/demo.npz
        - data/${key}/demo.json

  imitate_model:
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.imitate ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.npz
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/imitate.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.imitate
        - ${key}.train.start
      outs:
        - data/${key}/initial.json

  train_model:   # the experiment's first learner (variant=null)
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.train ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}/train
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/reporting/metrics.py
        - pipeline/core/numerics.py
        - pipeline/train.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/policy_file.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - workers
        - ${key}.plant
        - ${key}.policy
        - ${key}.learners
        - ${key}.train
      outs:
        - data/${key}/train


  analyse_model:   # closed-loop poles and margins on MuJoCo's linearisation, and a region-of-attraction slice
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.analyse_model ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/analyse_model.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.analyse
        - ${key}.train.start
      outs:
        - data/analysis/${key}/analysis.json

  generalise_model:   # every run's final policy from a slice of starts (the experiments with a generalise section)
    foreach: ${generalised}
    do:
      cmd: ${python} -m pipeline.generalise ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/generalise.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.generalise
        - policy_file
        - ${key}.train.start
      outs:
        - data/analysis/${key}/generalise.json

  references_model:   # the full-state LQR, the demonstrator, the imitation and the deployed run: return, 5 % errors (the experiments with a references section)
    foreach: ${referenced}
    do:
      cmd: ${python} -m pipeline.references ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/references.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/references.py
        - zpolicy/rollout.py
        - zpolicy/state_feedback.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.references
        - ${key}.train.start
      outs:
        - data/analysis/${key}/references.json

  score:   # Gymnasium's own score (extra gym) of the demonstrator, the imitation and the best learned run
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.score ${app} exp=${key} in_dir=data/${key} out_dir=data/gym/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - pipeline/score.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/policy_file.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.learners
        - ${key}.gym
        - ${key}.imitate.horizon
      outs:
        - data/gym/${key}

  media_model:   # a clip: the imitation beside the deployed learned run (the best final evaluation, as score deploys)
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.media ${app} exp=${key} in_dir=data/${key} out_dir=reports
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/media.py
        - pipeline/core/numerics.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/render.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.train.start
        - ${key}.media
      outs:
        - reports/media/${key}.gif:
            cache: false
        - reports/media/${key}.mp4:
            cache: false

  render_model:   # a figure: the first learner's returns per update (figures/<name>_learning.png)
    foreach: ${configured}
    do:
      cmd: ${python} -m pipeline.render ${app} exp=${key} in_dir=data/${key} out_dir=reports
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/train
        - pipeline/__init__.py
        - pipeline/core/app.py
        - pipeline/core/composition.py
        - pipeline/core/config.py
        - pipeline/experiments/__init__.py
        - pipeline/experiments/base.py
        - pipeline/experiments/configured.py
        - pipeline/experiments/configured_schema.py
        - pipeline/reporting/figures.py
        - pipeline/core/io.py
        - pipeline/core/jobs.py
        - pipeline/core/numerics.py
        - pipeline/render.py
        - zpolicy/__init__.py
        - zpolicy/_files.py
        - zpolicy/analysis_linear.py
        - zpolicy/analysis_margins.py
        - zpolicy/certify.py
        - zpolicy/controllers.py
        - zpolicy/demonstrators.py
        - zpolicy/estimators.py
        - zpolicy/exploration.py
        - zpolicy/gym.py
        - zpolicy/history.py
        - zpolicy/imitation.py
        - zpolicy/learn.py
        - zpolicy/learner_config.py
        - zpolicy/lifeline.py
        - zpolicy/linearise.py
        - zpolicy/parallel.py
        - zpolicy/plants/__init__.py
        - zpolicy/plants/base.py
        - zpolicy/plants/model.py
        - zpolicy/plants/model_params.py
        - zpolicy/policy.py
        - zpolicy/rollout.py
        - zpolicy/step_rules.py
        - zpolicy/streams.py
      params:
        - seed
        - ${key}.learners
      outs:
        - reports/figures/${key}_learning.png:
            cache: false

  gym_metrics:   # every configured experiment's Gymnasium score and control analysis in metrics files, its deployed policy beside them
    cmd: ${python} -m pipeline.gym_metrics ${app} in_dir=data out_dir=reports
    deps:
      - data/analysis   # analysis.json of every configured experiment, generalise.json and references.json of those with the step
      - data/gym
      - pipeline/__init__.py
      - pipeline/core/app.py
      - pipeline/core/composition.py
      - pipeline/core/config.py
      - pipeline/experiments/__init__.py
      - pipeline/gym_metrics.py
      - pipeline/core/io.py
      - pipeline/core/jobs.py
      - pipeline/core/numerics.py
      - zpolicy/__init__.py
      - zpolicy/_files.py
      - zpolicy/controllers.py
      - zpolicy/estimators.py
      - zpolicy/exploration.py
      - zpolicy/imitation.py
      - zpolicy/lifeline.py
      - zpolicy/policy.py
      - zpolicy/streams.py
    params:
      - configured
      - generalised
      - referenced
    metrics:
      - reports/metrics/gym.json:
          cache: false
      - reports/metrics/model_references.json:
          cache: false
      - reports/metrics/models.json:
          cache: false
    outs:
      - reports/policies:
          cache: false

plots:
  # Each curve its own colour: the templates in .dvc/plots/ colour by series and dash by revision
  # (DVC's own colour by revision), so `dvc plots diff` tells both apart. series: one line per y
  # column; trajectories: one line per value of `curve`, joined in `step` order. The page itself
  # (.dvc/config plots.html_template) carries Vega inline and renders offline: ci/vendor_vega.py.
  - reports/plots/fig5.csv:
      x: update
      y: [mean, min, max]
      template: series
      title: "Fig. 5: reward history of the ball interception"
      x_label: parameter update
      y_label: mean trial reward
  - reports/plots/fig4.csv:
      x: distance
      y: speed
      template: trajectories
      title: "Fig. 4: commanded speed against estimated ball distance"
      x_label: estimated ball distance (m), decreasing over time
      y_label: commanded speed (m/s)
  - fig4_time:
      x: {reports/plots/fig4.csv: time}
      y: {reports/plots/fig4.csv: speed}
      template: trajectories
      title: "Fig. 4 against time: commanded speed"
      x_label: time (s)
      y_label: commanded speed (m/s)
  - reports/plots/fig3.csv:
      x: update
      y: [reg_mean, unreg_mean, lqr_anchor]
      template: series
      title: "Fig. 3: reward improvement with and without the regularisation term"
      x_label: parameter update
      y_label: reward
