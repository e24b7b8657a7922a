"""Learning core: quantizers (grid, SVQ, SOM, ODA, value-aware ODA), divergences, normalisation and the hybrid
Q-learning agent. Imports nothing of the rest of camp_mujoco but the file helpers
(`camp_mujoco.files`: atomic writes, .npz checks), nothing of MuJoCo, and gymnasium only when
an agent is built or loaded (its spaces); works on any Gymnasium environment with a 1-D Box
observation and a Discrete action. (pyproject.toml's import-linter contracts check this.)"""

from .divergences import GeneralizedI, Mahalanobis, SquaredEuclidean, make_divergence
from .errors import AgentConfigError, CheckpointError, ObservationError
from .hybrid_q import HybridQAgent
from .normalization import OnlineCovariance, WelfordNormalizer
from .quantizers import (
    GridQuantizer,
    KDTreeQuantizer,
    Merge,
    ODAQuantizer,
    ValueAwareODAQuantizer,
    Prune,
    Quantizer,
    SOMQuantizer,
    Split,
    SVQQuantizer,
    apply_events,
    make_quantizer,
)
from .replay import ReplayBuffer

__all__ = [
    "HybridQAgent", "make_quantizer", "Quantizer", "GridQuantizer", "SVQQuantizer",
    "SOMQuantizer", "ODAQuantizer", "ValueAwareODAQuantizer", "KDTreeQuantizer", "Split", "Merge", "Prune", "apply_events",
    "SquaredEuclidean", "GeneralizedI", "Mahalanobis", "make_divergence", "WelfordNormalizer",
    "OnlineCovariance", "ReplayBuffer", "AgentConfigError", "CheckpointError", "ObservationError",
]
