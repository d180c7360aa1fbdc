"""Seal models of a Surface Effect Ship (docs/design.md 3.4; paper sections 2.5-2.6).

* :class:`BowFingerSeal` / :func:`bow_seal_response`: finger bow seal as a flat plate.
* :class:`SternBagSeal` / :func:`stern_bag_response`: bag stern seal with one internal web
  (inextensible, tension-only membrane of circular arcs; Newton solve with implicit differentiation).

All 2-D in the longitudinal x-z plane, multiplied by the cushion beam. Conventions: docs/design.md 2
(x forward, z up, heave up +, pitch bow down +, excess pressures, forces on the vessel).
"""

from .bow_finger import (
    BowFingerSeal as BowFingerSeal,
    BowSealResponse as BowSealResponse,
    body_to_earth as body_to_earth,
    bow_seal_response as bow_seal_response,
)
from .stern_bag import (
    STATUS_FOLD as STATUS_FOLD,
    STATUS_MESSAGES as STATUS_MESSAGES,
    SternBagResponse as SternBagResponse,
    SternBagSeal as SternBagSeal,
    stern_bag_response as stern_bag_response,
    stern_bag_shape as stern_bag_shape,
    wet_deck_height as wet_deck_height,
)
