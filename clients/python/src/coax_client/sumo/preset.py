"""The session config fields that make Coax's IDM SUMO's (``carFollowModel="IDM"``).

From a SUMO vType as the driver writes it (``IdmType``, coax_client/sumo/network.py):

| SUMO vType        | Coax (human ``idm`` family, docs/model.md §3.4; background, §2.4) |
| ----------------- | ------------------------------------------------------------------ |
| ``accel``         | ``a_max``                                                          |
| ``decel``         | ``b``                                                              |
| ``tau``           | ``time_gap``                                                       |
| ``minGap``        | ``min_gap``                                                        |
| ``delta``         | ``delta``                                                          |
| ``emergencyDecel``| ``b_max``                                                          |
| ``maxSpeed``      | ``v0`` (background; the human's is what Coax estimates)            |

with Coax's ``x`` = SUMO's ``getLanePosition`` (the front bumper) and ``length`` the
vType's, so Coax's bumper-to-bumper gap is SUMO's leader gap + ``minGap`` (the
driver checks it every step: ``max_gap_discrepancy``). The scenario's default
``IdmType`` is Coax's defaults, which is why ``scenario1`` sends none of these.
"""

from __future__ import annotations

from typing import Any

from ..models import BackgroundConfig, HumanConfig
from .network import IdmType


def sumo_idm_human(vtype: IdmType, **fields: Any) -> HumanConfig:
    """The human config whose ``idm`` family is ``vtype``'s IDM (other fields:
    ``fields``, e.g. ``model``, ``rationality``)."""
    return HumanConfig(a_max=vtype.accel, b=vtype.decel, time_gap=vtype.tau, min_gap=vtype.min_gap,
                       delta=vtype.delta, b_max=vtype.emergency_decel, **fields)


def sumo_idm_background(vtype: IdmType) -> BackgroundConfig:
    """The background config of SUMO background vehicles of ``vtype``."""
    return BackgroundConfig(a_max=vtype.accel, b=vtype.decel, v0=vtype.max_speed, time_gap=vtype.tau,
                            min_gap=vtype.min_gap, delta=vtype.delta, b_max=vtype.emergency_decel)
