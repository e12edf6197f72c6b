# Set-up and entry points. Needs only python3 and make: the first target that needs
# the environment creates .venv/ from uv.lock (bootstrapping uv with pip if missing).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
UV_VERSION := 0.13.8
UV := $(shell command -v uv 2>/dev/null || echo $(VENV)-tools/bin/uv)
BIN := $(VENV)/bin
export PATH := $(CURDIR)/$(BIN):$(PATH)
export UV_PROJECT_ENVIRONMENT := $(CURDIR)/$(VENV)
export DVC_NO_ANALYTICS := 1

.PHONY: all setup test test-fast test-smoke lint repro smoke bench params diff clean studies robust timings docs

all: test

$(VENV)-tools/bin/uv:
	$(PYTHON) -m venv $(VENV)-tools
	$(VENV)-tools/bin/pip install --quiet "uv==$(UV_VERSION)"

$(VENV)/.synced: uv.lock pyproject.toml | $(UV)
	$(UV) sync --frozen --all-extras --all-groups --compile-bytecode --python $(PYTHON)
	$(BIN)/python -m compileall -q zpolicy pipeline ci
	touch $@

setup: $(VENV)/.synced  ## create .venv from uv.lock

test: setup  ## run the test suite (tests/ but tests/smoke/; about 3 min on 2 cores)
	$(BIN)/python -m pytest --ignore=tests/smoke

test-fast: setup  ## the tests not marked slow (the edit loop, about 15 s); `make test` runs them all
	$(BIN)/python -m pytest --ignore=tests/smoke -m "not slow"

test-smoke: setup  ## the tests of the DVC pipeline (tests/smoke/: one probed smoke `dvc repro` in a copy, about 5 min; .ci/run)
	$(BIN)/python -m pytest tests/smoke

lint: setup  ## ruff's checks ([tool.ruff] in pyproject.toml) on the library, the pipeline, the tests and ci/; mypy's ([tool.mypy]) on the library and the pipeline
	$(BIN)/ruff check zpolicy pipeline tests ci
	$(BIN)/mypy

repro: setup  ## regenerate every figure and metric (the full pipeline), then print the stage wall times
	$(BIN)/python -m pipeline.tools.compose --check
	$(BIN)/dvc repro
	@$(BIN)/python -m pipeline.tools.timings logs/timings

timings: setup  ## wall time of each stage of the last `dvc repro` (logs/timings/)
	@$(BIN)/python -m pipeline.tools.timings logs/timings

params: setup  ## recompose params.yaml from conf/
	$(BIN)/python -m pipeline.tools.compose

smoke: setup  ## rerun the smoke pipeline in a temporary copy and rewrite reports/smoke/ (commit it)
	$(BIN)/python ci/smoke.py update

docs: setup  ## build the documentation site into site/ (mkdocs, strict, offline; open site/index.html)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

BASE ?= HEAD
HEAD ?=
diff: setup  ## params, metrics and figures of BASE=<rev> against HEAD=<rev> (default: the working tree)
	$(BIN)/python ci/diff.py --base '$(BASE)' $(if $(strip $(HEAD)),--head '$(HEAD)')

bench: setup  ## training loop vs bare MuJoCo stepping: interleaved CPU-time ratio and growth table (< 2 min)
	$(BIN)/python -m pipeline.tools.bench

clean:
	rm -rf $(VENV) $(VENV)-tools outputs multirun logs site

STUDIES ?= trials sigma degree estimator step regulariser
studies: setup  ## run the studies (conf/sweep/; about 35 min on 2 cores, then `make robust`) and rewrite reports/studies/ (commit it)
	@failed=""; for s in $(STUDIES); do \
	  echo "== study $$s"; \
	  $(BIN)/python -m pipeline.stages.train -m +sweep=$$s hydra/launcher=local workers=1 progress=false resume=true \
	    || failed="$$failed $$s"; \
	done; \
	$(BIN)/python -m pipeline.tools.study multirun/studies --out reports/studies --studies $(STUDIES); \
	[ $$? -le 3 ] || exit 1; \
	echo "== the best setting at the paper's full size (20 runs x 200 updates)"; \
	best=$$($(BIN)/python -m pipeline.tools.study multirun/studies --out reports/studies --studies $(STUDIES) --pick-best) \
	  || exit 1; \
	$(BIN)/python -m pipeline.stages.train -m $$best cartpole.train.runs=20 hydra.sweep.dir=multirun/studies/best \
	  workers=2 progress=false resume=true || failed="$$failed best"; \
	$(BIN)/dvc repro train@cartpole-reg train@cartpole-unreg || exit 1; \
	$(BIN)/python -m pipeline.tools.study multirun/studies --out reports/studies --studies best --beside data/cartpole/train; \
	[ $$? -le 3 ] || exit 1; \
	if [ -n "$$failed" ]; then echo "studies with a failed job (see their tables):$$failed"; exit 1; fi
	$(MAKE) robust

robust: setup  ## the robust-learning study (conf/sweep/robust.yaml; about 30 min on 2 cores): reports/studies/robust/, reports/metrics/robust.json
	$(BIN)/dvc repro train@cartpole-reg references analyse
	$(BIN)/python -m pipeline.stages.train -m +sweep=robust hydra/launcher=local workers=1 progress=false resume=true
	$(BIN)/python -m pipeline.stages.train -m +arm=robust-best variant=reg cartpole.train.runs=20 \
	  hydra.sweep.dir=multirun/robust/best workers=2 progress=false resume=true
	$(BIN)/python -m pipeline.stages.train -m +arm=robust-certify_alpha0 variant=reg cartpole.train.runs=20 \
	  hydra.sweep.dir=multirun/robust/certify_alpha0 workers=2 progress=false resume=true
	$(BIN)/python -m pipeline.tools.robust --data data/cartpole --references reports/metrics/references.json \
	  --out reports/studies --metrics reports/metrics --arm paper=data/cartpole/train/reg \
	  --arm certify=multirun/robust/arms/0 --arm certify_alpha0=multirun/robust/arms/1 \
	  --arm starts=multirun/robust/arms/2 --arm perturb=multirun/robust/arms/3 \
	  --arm sampled=multirun/robust/arms/4 --arm best_10=multirun/robust/arms/5 --arm best=multirun/robust/best/0 \
	  --arm certify_alpha0_20=multirun/robust/certify_alpha0/0
