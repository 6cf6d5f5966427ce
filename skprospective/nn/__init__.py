"""Torch modules: backbones, task heads, the prospective dynamics model, progressive columns.

Nothing here knows about scikit-learn.
"""

from ._backbones import BACKBONES, get_backbone_class, make_backbone
from ._dynamics import DynamicsModel
from ._ensemble import DynamicsEnsemble, Rollout
from ._heads import FeedForwardHead, MultiTaskNet
from ._inference import InferenceModule
from ._lstm import LSTMBackbone
from ._mlp import LinearBackbone, MLPBackbone
from ._pnn import LATERALS, ProgressiveColumns
from ._recognizer import (
    FeatureClassifier,
    FoldedSummaryClassifier,
    SummaryClassifier,
    WindowClassifier,
)
from ._sizing import backbone_parameter_table, count_parameters, size_backbone
from ._tcn import TCNBackbone
from ._transformer import TransformerBackbone

__all__ = [
    "BACKBONES",
    "LATERALS",
    "DynamicsEnsemble",
    "DynamicsModel",
    "FeatureClassifier",
    "FeedForwardHead",
    "FoldedSummaryClassifier",
    "InferenceModule",
    "LSTMBackbone",
    "LinearBackbone",
    "MLPBackbone",
    "MultiTaskNet",
    "ProgressiveColumns",
    "Rollout",
    "SummaryClassifier",
    "TCNBackbone",
    "TransformerBackbone",
    "WindowClassifier",
    "backbone_parameter_table",
    "count_parameters",
    "get_backbone_class",
    "make_backbone",
    "size_backbone",
]
