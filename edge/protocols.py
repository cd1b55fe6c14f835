"""What the daemon needs from its collaborators, as Protocols (structural types).

``edge.source.Source`` satisfies :class:`FrameSource` and ``edge.pipeline.Pipeline`` satisfies
:class:`RowPipeline`; tests may pass any object with the same members.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from edge.inference import ModelInfo
    from edge.pipeline import Result
    from edge.steering import SteeringEstimator
    from edge.types import Frame


class FrameSource(Protocol):
    """A camera or replay: ``read()`` returns the next frame or raises ``edge.source.SourceError``."""

    def read(self) -> Frame: ...

    def close(self) -> None: ...


class HasModelInfo(Protocol):
    """A loaded row model: name, sha256 and path in ``info``."""

    @property
    def info(self) -> ModelInfo: ...


class RowPipeline(Protocol):
    """One frame in, rows and a steering estimate out (``edge.pipeline.Pipeline``)."""

    @property
    def model(self) -> HasModelInfo: ...

    @property
    def steering(self) -> SteeringEstimator: ...

    def process(self, frame: Frame, age_s: float | None = None, waited_s: float = 0.0) -> Result: ...
