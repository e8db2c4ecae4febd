"""The belief as the wrapper puts it in ``info["coax"]``.

Reads the fields a server may or may not send (credible intervals, the model-fit
signal, out-of-grid warnings: newer servers) from the typed model when the client
knows them, else from its ``extra`` (fields the client does not know yet), so the
wrapper works against both.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional


def _field(obj: Any, name: str) -> Any:
    value = getattr(obj, name, None)
    if value is None:
        value = getattr(obj, "extra", {}).get(name)
    return value


def _plain(value: Any) -> Any:
    """JSON-like values (dataclasses of the client become dicts)."""
    to_dict = getattr(value, "to_dict", None)
    if callable(to_dict):
        return to_dict()
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def summary(answer: Any) -> Dict[str, Any]:
    """``estimate`` (``map``, ``mean``), ``models``, ``map_model``, ``entropy``, and
    when the server sends them ``level``, ``intervals``, ``sd``, ``fit``,
    ``evidence``. ``answer`` is an observation answer or a session view."""
    estimate = answer.estimate
    map_model = _field(estimate, "map_model")
    out: Dict[str, Any] = {
        "estimate": {"map": dict(estimate.map), "mean": dict(estimate.mean)},
        "models": dict(estimate.models) if estimate.models is not None else None,
        "map_model": str(getattr(map_model, "value", map_model)) if map_model is not None else None,
        "entropy": float(answer.entropy),
    }
    for name in ("level", "intervals", "sd", "fit", "evidence"):
        value = _field(estimate, name)
        if value is not None:
            out[name] = _plain(value)
    return out


def warnings_of(answer: Any) -> List[Dict[str, Any]]:
    """The observation answer's ``warnings`` (``[]`` from a server without them)."""
    value: Optional[Any] = _field(answer, "warnings")
    return [_plain(w) for w in value] if value else []
