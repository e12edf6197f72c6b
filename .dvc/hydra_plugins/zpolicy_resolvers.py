"""conf/'s OmegaConf resolvers (``${zpolicy_model_file:}``, ``${zpolicy_configuring:<step>}``, ``${zpolicy_learners:}``)
for DVC's Hydra mode.

``dvc exp run -S key=value`` composes ``conf/`` into ``params.yaml`` inside DVC's own process, which never
imports the pipeline: without this module the composition ended in ``UnsupportedInterpolationType``.
DVC puts ``hydra.plugins_path`` (``.dvc/config``: ``.dvc``) on ``sys.path`` while Hydra discovers its
plugins, and Hydra imports every module of the ``hydra_plugins`` namespace package: importing
:mod:`pipeline.core.composition` registers the resolvers. The pipeline's own compositions register them
themselves (``python -m pipeline.tools.compose``, every stage).
"""

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])  # the repository (.dvc/hydra_plugins/<this file>)
if _ROOT not in sys.path:
    sys.path.append(_ROOT)

import pipeline.core.composition  # noqa: E402, F401  (registers the resolvers on import)
