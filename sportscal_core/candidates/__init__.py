"""Where starting poses come from (DESIGN.md "candidates"): database retrieval by edge
feature, and camera hypotheses from the straight lines of the edge image, behind one
Protocol (:class:`CandidateSource`)."""
from .base import CandidateSource
from .line_hypotheses import LineHypothesisSource
from .lines import ImageLines, find_lines
from .retrieval import RetrievalSource

__all__ = ["CandidateSource", "ImageLines", "LineHypothesisSource", "RetrievalSource",
           "find_lines"]
