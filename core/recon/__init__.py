"""Acoustic structure from motion: the operator's clicks become 3D landmarks (active-labelling paper,
Sec. III-B): sonar factors, the factor graph (batch LM, iSAM2), data association (JCBB), the pipeline."""

from .graph import Click, IncrementalRecon, ReconParams, ReconResult, solve_batch
from .pipeline import ReconReport, reconstruct, store

__all__ = ["Click", "IncrementalRecon", "ReconParams", "ReconReport", "ReconResult", "reconstruct", "solve_batch", "store"]
