# The pipeline: `dvc repro` regenerates every figure and metric from nothing.
# Each stage is a Hydra app, the module pipeline/stages/<stage>.py, reading params.yaml (--config-dir .
# --config-name params), with Hydra's run directory switched off; its folders come from here and only
# here (in_dir=, out_dir=). A stage is named as its module (render@cartpole runs pipeline.stages.render
# with exp=cartpole). The configured experiments' groups (demonstrate_model, imitate_model, train_model,
# generalise_model, references_model, media_model, render_model) run the paper's modules over
# params.yaml's configured (generalised, referenced), with other deps: DVC's foreach takes no per-item
# list of deps (`deps: ${item.deps}` fails its schema, `- ${item.deps}` cannot interpolate a list), and
# those items come from the composition of conf/ (a new plant needs no edit here), so one module runs in
# two groups, <stage> and <stage>_model (analyse_model is a module of its own). Where the items are this
# file's own (render, media: the vars figures and clips), an item lists its entries at the other's
# length and the shorter repeats one, which DVC reads once (docs/layout.md, "Stage names").
# Its deps: are exactly the files of zpolicy/ and pipeline/ it imports (at run time, lazy imports
# included) and opens (the MJCF files), plus its data inputs; its params: exactly the keys it
# reads. The code a whole group imports is one entry, deps/<group>: a folder of relative symbolic
# links to exactly those files (DVC hashes the files behind them, so an edited module makes stale
# the groups that link it; deps/README.md), which keeps a stage's code to one entry of dvc.lock instead
# of about forty (DVC rewrites the whole file after every stage); what differs by item (the
# experiment's module, the plant's package) is listed here. tests/smoke/test_dvc_deps.py records
# both in a smoke `dvc repro` and holds the links and this file to them, so a change reruns exactly
# the stages it can affect, and a new module reruns none; when that test fails after a change of
# imports, it prints the links to add or remove. A plant is a package (zpolicy/plants/<plant>/: its
# code and MJCF), so that a foreach item names it in one entry. Wall times go to logs/timings/ (no
# stage's dependency, not hashed by DVC; `make timings`).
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
  # The items of media and render, one per experiment with a module of its own. DVC takes no per-item list
  # (`deps: ${item.deps}` fails its schema, `- ${item.deps}` "Cannot interpolate data of type 'list'"), but it
  # indexes one (`${item.clips[1]}`): so an item lists each kind of entry at the same length as the other, and
  # the one with fewer repeats an entry, which DVC reads once (one output, one key).
  - clips:
      cartpole:   # the imitation beside the best regularised run (cartpole_reg), the worst unregularised run
        plant: cartpole          # zpolicy/plants/<plant>: its package and MJCF
        variant: "null"          # media reads every learner its clips name: the first is the default
        trained: train           # data/<exp>/<trained>: the histories its clips pick from (reg and unreg)
        clips: [cartpole_reg, cartpole_unreg]
      robot:      # the imitation beside the best seed's optimised interception
        plant: ball_interception
        variant: enac
        trained: train/enac
        clips: [robot, robot]    # one clip
  - figures:
      cartpole:   # Figure 3, plots/fig3.csv and metrics/cartpole.json
        plant: cartpole/__init__.py   # the figures import the package and open no MJCF
        deps: [data/cartpole/generalise.json, data/cartpole/anchor.json, pipeline/reporting/efficiency.py]
        params: [cartpole.learners, cartpole.learners]   # no key beyond seed and <exp>.learners
        figures: [fig3.png, fig3.png, fig3.png]
        plots: [fig3.csv, fig3.csv]
      robot:      # Figures 4 and 5, plots/fig{4,5}.csv and metrics/robot.json
        plant: ball_interception
        deps: [data/robot/evaluate/enac/evaluate.json, data/robot/evaluate/no_line_search/evaluate.json,
               data/robot/demo.npz]
        params: [robot.plant, robot.evaluate]
        figures: [fig4.png, fig4_time.png, fig5.png]
        plots: [fig4.csv, fig5.csv]

stages:
  demonstrate:
    foreach: ${modules}   # the experiments with a module of their own, each with its plant's package (zpolicy/plants/<plant>/)
    do:
      cmd: ${python} -m pipeline.stages.demonstrate ${app} exp=${key} out_dir=data/${key}
      deps:
        - deps/demonstrate
        - pipeline/experiments/${key}.py
        - zpolicy/plants/${item.plant}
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
      cmd: ${python} -m pipeline.stages.imitate ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}
      deps:
        - data/${key}/demo.npz
        - deps/imitate
        - pipeline/experiments/${key}.py
        - zpolicy/plants/${item.plant}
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
        ${python} -m pipeline.stages.train ${app} exp=${item.experiment} variant=${item.variant}
        in_dir=data/${item.experiment} out_dir=data/${item.experiment}/train/${item.variant}
      deps:
        - data/${item.experiment}/initial.json
        - deps/train
        - pipeline/experiments/${item.experiment}.py
        - zpolicy/plants/${item.plant}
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
    cmd: ${python} -m pipeline.stages.anchor ${app} exp=cartpole out_dir=data/cartpole
    deps:
      - deps/anchor
    params:
      - seed
      - cartpole.plant
      - cartpole.anchor
      - cartpole.train.start
    outs:
      - data/cartpole/anchor.json

  generalise:
    cmd: ${python} -m pipeline.stages.generalise ${app} exp=cartpole in_dir=data/cartpole out_dir=data/cartpole
    deps:
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - deps/generalise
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
        ${python} -m pipeline.stages.evaluate ${app} exp=${item.experiment} variant=${item.variant} in_dir=data/${item.experiment}
        out_dir=data/${item.experiment}/evaluate/${item.variant}
      deps:
        - data/${item.experiment}/train/${item.variant}
        - deps/evaluate
        - pipeline/experiments/${item.experiment}.py
        - zpolicy/plants/${item.plant}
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
    cmd: ${python} -m pipeline.stages.analyse ${app} exp=cartpole in_dir=data/cartpole out_dir=data/cartpole
    deps:
      - data/cartpole/initial.json
      - data/cartpole/anchor.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - deps/analyse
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

  render_analysis:
    # the control analysis's figures and metrics
    cmd: ${python} -m pipeline.stages.render_analysis ${app} exp=cartpole in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/analysis.json
      - data/cartpole/analysis.npz
      - data/cartpole/initial.json
      - data/cartpole/train/reg
      - data/cartpole/train/unreg
      - deps/render_analysis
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
    cmd: ${python} -m pipeline.stages.references ${app} exp=cartpole variant=reg in_dir=data/cartpole out_dir=reports
    deps:
      - data/cartpole/train/reg
      - data/cartpole/generalise.json
      - deps/references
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

  media:
    # clips, each a GIF and its MP4 (a configured experiment's: media_model)
    foreach: ${clips}   # vars above
    do:
      cmd: >-
        ${python} -m pipeline.stages.media ${app} exp=${key} variant=${item.variant} in_dir=data/${key}
        out_dir=reports
      deps:
        - data/${key}/initial.json
        - data/${key}/${item.trained}   # the histories its clips pick from
        - deps/media
        - pipeline/experiments/${key}.py
        - zpolicy/plants/${item.plant}
      params:
        - seed
        - ${key}.plant
        - ${key}.policy
        - ${key}.train.start
      outs:
        - reports/media/${item.clips[0]}.gif:
            cache: false
        - reports/media/${item.clips[0]}.mp4:
            cache: false
        - reports/media/${item.clips[1]}.gif:
            cache: false
        - reports/media/${item.clips[1]}.mp4:
            cache: false

  render:
    # the paper's figures, the CSVs behind them and the metrics (a configured experiment's: render_model)
    foreach: ${figures}   # vars above
    do:
      cmd: ${python} -m pipeline.stages.render ${app} exp=${key} in_dir=data/${key} out_dir=reports
      deps:
        - data/${key}/train
        - data/${key}/initial.json
        - data/${key}/demo.json
        - ${item.deps[0]}
        - ${item.deps[1]}
        - ${item.deps[2]}
        - deps/render
        - pipeline/experiments/${key}.py
        - zpolicy/plants/${item.plant}
      params:
        - seed
        - ${key}.learners
        - ${item.params[0]}
        - ${item.params[1]}
      outs:
        - reports/figures/${item.figures[0]}:
            cache: false
        - reports/figures/${item.figures[1]}:
            cache: false
        - reports/figures/${item.figures[2]}:
            cache: false
        - reports/plots/${item.plots[0]}:
            cache: false
        - reports/plots/${item.plots[1]}:
            cache: false
      metrics:
        - reports/metrics/${key}.json:
            cache: false

  report:
    cmd: ${python} -m pipeline.stages.report ${app} in_dir=reports out_dir=reports
    deps:
      - reports/metrics/cartpole.json
      - reports/metrics/robot.json
      - reports/metrics/analysis.json
      - reports/metrics/references.json
      - reports/metrics/gym.json
      - reports/metrics/models.json
      - reports/metrics/model_references.json
      - reports/media              # every experiment's clips (stages media, media_model), each named in the report
      - reports/figures            # every experiment's figures (stages render, render_analysis, render_model)
      - reports/studies           # committed by `make studies`, never run by dvc repro
      - deps/report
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
      cmd: ${python} -m pipeline.stages.demonstrate ${app} exp=${key} out_dir=data/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - deps/demonstrate_model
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
      cmd: ${python} -m pipeline.stages.imitate ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.npz
        - deps/imitate_model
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
      cmd: ${python} -m pipeline.stages.train ${app} exp=${key} in_dir=data/${key} out_dir=data/${key}/train
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - deps/train_model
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
      cmd: ${python} -m pipeline.stages.analyse_model ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - deps/analyse_model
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
      cmd: ${python} -m pipeline.stages.generalise ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - data/${key}/train
        - deps/generalise_model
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
      cmd: ${python} -m pipeline.stages.references ${app} exp=${key} in_dir=data/${key} out_dir=data/analysis/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - deps/references_model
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
      cmd: ${python} -m pipeline.stages.score ${app} exp=${key} in_dir=data/${key} out_dir=data/gym/${key}
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/demo.json
        - data/${key}/initial.json
        - data/${key}/train
        - deps/score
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
      cmd: ${python} -m pipeline.stages.media ${app} exp=${key} in_dir=data/${key} out_dir=reports
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/initial.json
        - data/${key}/train
        - deps/media_model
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
      cmd: ${python} -m pipeline.stages.render ${app} exp=${key} in_dir=data/${key} out_dir=reports
      deps:
        - ${item.model_file}   # the MJCF its plant reads (configured.<name>.model_file)
        - data/${key}/train
        - deps/render_model
      params:
        - seed
        - ${key}.learners
      outs:
        - reports/figures/${key}_learning.png:
            cache: false

  gym_metrics:   # every configured experiment's Gymnasium score and control analysis in metrics files, its deployed policy beside them
    cmd: ${python} -m pipeline.stages.gym_metrics ${app} in_dir=data out_dir=reports
    deps:
      - data/analysis   # analysis.json of every configured experiment, generalise.json and references.json of those with the step
      - data/gym
      - deps/gym_metrics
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
