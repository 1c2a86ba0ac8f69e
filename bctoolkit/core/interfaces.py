"""The small interfaces every plugin implements, and the optional hooks some offer.

Plugins are constructed as ``cls(config, ...)`` by :func:`bctoolkit.core.config.build` and
carry a pydantic ``Config`` (subclass of ``PluginConfig``) selected by ``kind``. All batched
methods take pose hypotheses as (N, 3) arrays and vectorise over them. Optional hooks are
``typing.Protocol``s, tested with ``isinstance`` (see ``docs/architecture.md``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.observations import ContactObservation, ContactPrediction, DepthObservation

__all__ = ["Likelihood", "ContactModel", "Renderer", "Estimator", "Policy", "RobotAdapter",
           "Executor", "HasCandidates", "HasStopTest", "HasJointLikelihood",
           "PairwiseLikelihood", "BatchedPairwiseLikelihood", "FusedDepthScorer",
           "HasEntryAlternative", "BatchedContactModel", "BatchedEntryAlternative", "Closable",
           "HasInsertionUpdate"]


class Likelihood(ABC):
    """log p(o | x, a) for a batch of hypotheses: finite or -inf, never NaN."""

    Config = PluginConfig

    @abstractmethod
    def log_likelihood(self, poses: np.ndarray, obs,
                       action: ProbeAction | None = None) -> np.ndarray:
        """(N, 3) poses -> (N,) log-likelihoods."""


class ContactModel(ABC):
    """Contact forward model S(x, a): the guarded dip under each pose hypothesis."""

    Config = PluginConfig

    @abstractmethod
    def simulate(self, poses: np.ndarray, action: ProbeAction) -> ContactPrediction:
        """(N, 3) hypotheses -> batched prediction; failures are marked invalid, not raised."""


class Renderer(ABC):
    """Depth renderer of the hole block (and table) under planar pose hypotheses."""

    Config = PluginConfig

    @abstractmethod
    def render(self, poses: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N, H, W) camera-frame depth [m]; 0 marks "no return"."""

    def set_camera(self, intrinsics, X_WC: np.ndarray) -> None:  # optional
        raise NotImplementedError(f"{type(self).__name__} has a fixed camera")


class Estimator(ABC):
    """A pose estimator over the hole's planar pose; never sees ground truth."""

    Config = PluginConfig

    @abstractmethod
    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None: ...

    @abstractmethod
    def update(self, obs: DepthObservation | ContactObservation,
               action: ProbeAction | None = None) -> dict:
        """Incorporate one observation; returns per-step diagnostics (a JSON-able dict)."""

    @abstractmethod
    def belief(self):
        """A ParticleBelief or GaussianBelief."""

    @abstractmethod
    def estimate(self) -> np.ndarray:
        """Point estimate (3,)."""

    #: whether the estimator uses contact observations (vision-only variants skip probing)
    uses_contact: bool = True


class Policy(ABC):
    """Chooses the next probe from a finite candidate set."""

    Config = PluginConfig

    @abstractmethod
    def select(self, belief, candidates: list[ProbeAction],
               rng: np.random.Generator) -> ProbeAction: ...

    def bind(self, estimator: Estimator) -> None:  # optional: share the estimator's likelihood
        return None


class RobotAdapter(ABC):
    """The world (simulated, replayed or real). Estimators see only these observations."""

    Config = PluginConfig

    @abstractmethod
    def observe_depth(self) -> DepthObservation: ...

    @abstractmethod
    def probe(self, action: ProbeAction) -> ContactObservation: ...

    @abstractmethod
    def insert(self, pose: np.ndarray):
        """Insert at the estimated planar pose; returns an ``InsertionResult``."""

    def ground_truth(self) -> np.ndarray:  # optional: only the experiment runner calls it
        raise NotImplementedError(f"{type(self).__name__} has no ground truth")

    def close(self) -> None:
        return None


class Executor(ABC):
    """Runs independent jobs (episodes) and yields results as they finish."""

    Config = PluginConfig

    @abstractmethod
    def map_unordered(self, fn, jobs):
        """Yield (job, result_or_exception) in completion order."""


# ----------------------------------------------------------------------------- optional hooks
@runtime_checkable
class HasCandidates(Protocol):
    """A policy that builds its own finite candidate set A_dip around a belief."""

    def candidates(self, belief) -> list[ProbeAction]: ...


@runtime_checkable
class HasStopTest(Protocol):
    """A policy or estimator with a stopping criterion besides the probe budget."""

    def should_stop(self, belief) -> bool: ...


@runtime_checkable
class HasJointLikelihood(Protocol):
    """An estimator whose contact updates use a joint likelihood (eq. 12) that a policy may share;
    ``None`` when the estimator has none."""

    joint_likelihood: Likelihood | None


@runtime_checkable
class PairwiseLikelihood(Protocol):
    """A likelihood that scores every hypothesis against the observation simulated from every
    other: (K, 3) poses -> (K, K), entry [i, j] = log p(o_i | x_j, a) (Alg. 1)."""

    def pairwise_log_likelihood(self, poses: np.ndarray, action: ProbeAction) -> np.ndarray: ...


@runtime_checkable
class BatchedPairwiseLikelihood(Protocol):
    """:class:`PairwiseLikelihood` for every candidate action at once: (K, 3) poses and |A|
    actions -> (|A|, K, K), entry [m] = ``pairwise_log_likelihood(poses, actions[m])``."""

    def pairwise_log_likelihoods(self, poses: np.ndarray,
                                 actions: list[ProbeAction]) -> np.ndarray: ...


@runtime_checkable
class BatchedContactModel(Protocol):
    """A contact model that simulates K hypotheses under |A| actions in one call: a prediction
    of |A|·K hypotheses, action-major (rows m·K .. m·K + K - 1 are ``simulate(poses,
    actions[m])``)."""

    def simulate_actions(self, poses: np.ndarray,
                         actions: list[ProbeAction]) -> ContactPrediction: ...


@runtime_checkable
class BatchedEntryAlternative(Protocol):
    """:class:`HasEntryAlternative` for a :class:`BatchedContactModel` prediction of |A|·K
    hypotheses (action-major)."""

    def entry_alternative_actions(self, poses: np.ndarray, actions: list[ProbeAction],
                                  pred: ContactPrediction
                                  ) -> tuple[np.ndarray, ContactPrediction]: ...


@runtime_checkable
class FusedDepthScorer(Protocol):
    """A renderer that sums the per-pixel depth score (eq. 7) inside its render pass."""

    def render_scores(self, poses: np.ndarray, obs_window: np.ndarray, bg_scores: np.ndarray,
                      A: float, inv_b: float, c: float,
                      occluder: np.ndarray | None = None) -> np.ndarray: ...


@runtime_checkable
class HasEntryAlternative(Protocol):
    """A rigid contact model that also offers the slip-in outcome of a peg overhanging the rim:
    returns (d (N,) [m], the prediction had the peg entered the pocket)."""

    def entry_alternative(self, poses: np.ndarray, action: ProbeAction,
                          pred: ContactPrediction) -> tuple[np.ndarray, ContactPrediction]: ...


@runtime_checkable
class Closable(Protocol):
    """Anything holding resources (GL contexts, simulators, files) released by ``close()``."""

    def close(self) -> None: ...


@runtime_checkable
class HasInsertionUpdate(Protocol):
    """An estimator that takes an insertion's outcome as evidence: ``update_insertion(u,
    success, reason)`` weighs the belief by log p(outcome | x, u) (u (3,) the commanded planar
    pose); ``insertion_pose()`` (3,) is where its belief predicts the highest success."""

    def update_insertion(self, pose: np.ndarray, success: bool, reason: str = "") -> dict: ...

    def insertion_pose(self) -> np.ndarray: ...


@runtime_checkable
class HasWorldDraw(Protocol):
    """A world that draws its own as-built deviations per scenario: ``world_draw`` is that
    draw as plain data (profile, deviations; m, rad) for recordings and episode summaries."""

    @property
    def world_draw(self) -> dict: ...
