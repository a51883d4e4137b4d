"""Common base of the case-file sections.

Every section is a pydantic v2 model that refuses unknown keys. Angles are
written in case files in degrees, in keys ending in ``_deg``; the code reads
them in radians through the same name without the suffix:
``case.flight.angle_of_attack`` is ``radians(case.flight.angle_of_attack_deg)``.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
"""A 3-vector [x, y, z] (its key gives the unit)."""

POSITION_LIMIT = 1e3
"""The largest position component [m] a case may give: a vehicle a kilometre across is no flapping-wing vehicle, and
a position of 1e300 m makes the geometry singular (found by the key fuzzer, tests/fsi/test_fuzz_every_key.py)."""
Position3 = Annotated[list[Annotated[float, Field(ge=-POSITION_LIMIT, le=POSITION_LIMIT)]], Field(min_length=3,
                                                                                                  max_length=3)]
"""A position [x, y, z] [m], each component within +-POSITION_LIMIT."""


class Section(BaseModel):
    """A case-file section: strict keys and types, finite numbers, validated on assignment."""

    # strict: `true` is no velocity and "5" no number; allow_inf_nan=False: 1e400 (inf) and nan are no values
    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False, strict=True, allow_inf_nan=False)

    def __getattr__(self, name: str):
        # Radian view of every `<name>_deg` field (scalars and lists of scalars).
        fields = type(self).model_fields
        if not name.startswith("_") and f"{name}_deg" in fields:
            value = getattr(self, f"{name}_deg")
            if value is None:
                return None
            if isinstance(value, (list, tuple)):
                return [math.radians(v) for v in value]
            return math.radians(value)
        return super().__getattr__(name)

Direction3 = Annotated[list[Annotated[float, Field(ge=-1e3, le=1e3)]], Field(min_length=3, max_length=3)]
"""A direction [x, y, z] (any length; each component within +-1e3: 1e300 overflows its norm)."""


def _no_nul(text: str) -> str:
    if "\x00" in text:
        raise ValueError("a path cannot hold a NUL character")
    return text


PathText = Annotated[str, AfterValidator(_no_nul)]
"""A file or folder named in the case file: any text a file system takes (no NUL)."""
