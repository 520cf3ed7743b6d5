"""Which informative-frame network a session uses: the bundled weights, or weights trained in (and
stored inside) this session. Each is a `WeightsId`; the session remembers the operator's choice, and
scoring, live scoring and the queue all take the same one, so trained weights are used, not lost."""

from __future__ import annotations

from dataclasses import dataclass

from ..session.provenance import WeightsId
from ..session.session import Session
from .scoring import FrameScorer, default_weights_path, weights_bytes

KIND = "informative-weights"
PREFERENCE = "informative_weights"          # session meta: the chosen WeightsId.key


@dataclass(frozen=True)
class WeightsChoice:
    id: WeightsId
    model_id: int | None                    # stored in the session; None: the bundled file

    @property
    def label(self) -> str:
        return self.id.label


def bundled() -> WeightsChoice:
    from ..io.safetensors_meta import header_metadata
    data = default_weights_path().read_bytes()
    return WeightsChoice(WeightsId.of_bytes(header_metadata(data).get("arch", "atrous"), data, "bundled"), None)


def choices(session: Session) -> list[WeightsChoice]:
    """Bundled first, then the session's own, newest last."""
    out = [bundled()] if default_weights_path().exists() else []
    for m in session.models(KIND):
        out.append(WeightsChoice(WeightsId(m.params["arch"], m.data_hash or "", f"trained in this session #{m.id}"),
                                 m.id))
    return out


def chosen(session: Session) -> WeightsChoice:
    """The operator's choice; by default the newest weights trained in this session, else the bundled."""
    cs = choices(session)
    key = session.store.get_meta(PREFERENCE)
    for c in cs:
        if c.id.key == key:
            return c
    if not cs:
        from ..errors import InputError
        raise InputError(f"{default_weights_path()}: bundled weights missing and none trained in {session.path}")
    return cs[-1]


def choose(session: Session, choice: WeightsChoice) -> None:
    session.store.set_meta(PREFERENCE, choice.id.key)
    session.events.models_changed.emit()


def scorer(session: Session, choice: WeightsChoice | None = None) -> FrameScorer:
    c = choice or chosen(session)
    if c.model_id is None:
        return FrameScorer.load()
    return FrameScorer.from_bytes(session.model_blob(c.model_id), c.id.origin, f"{session.path} weights #{c.model_id}")


def store_trained(session: Session, model, arch: str, hparams: dict, meta: dict) -> WeightsChoice:
    """Keep trained weights inside the session (safetensors bytes), chosen from now on."""
    data = weights_bytes(model, arch, hparams, meta)
    wid = WeightsId.of_bytes(arch, data)
    mid = session.add_model(KIND, f"{arch} trained", {"arch": arch, "hparams": hparams, **meta}, data, wid.sha256)
    c = WeightsChoice(WeightsId(arch, wid.sha256, f"trained in this session #{mid}"), mid)
    choose(session, c)
    return c


def queue_pair(session: Session, choice: WeightsChoice | None = None):
    """The queue's (T_info, persist) for this network (queue_defaults): the tuned pair of the bundled
    weights; for weights trained in the session, their own suggested T_info and the paper's persist 1."""
    from ..proposal.queue_defaults import queue_defaults
    c = choice or chosen(session)
    if c.model_id is None:
        return queue_defaults()
    params = next((m.params for m in session.models(KIND) if m.id == c.model_id), {})
    return queue_defaults(c.id.sha256, params)
