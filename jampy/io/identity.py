"""What a jampy file says it is, required and checked by every reader: one line naming the file and the field.

Every file of a run records its identity and provenance in global attributes (docs/outputs.md): the
system's ``seed``, the simulation configuration's ``config_hash``, the analysis configuration's
``analysis_hash``, and the outcome (``status``, ``event_frame``, ...). A reader never stands in a default for
one of them: a file without one, or with a value outside its vocabulary or range, is refused
(:class:`IdentityError`, a ``ValueError``), because a default would let a copied or edited file be counted
as another system (seed), merged into another configuration (hashes) or read as another outcome.

- :func:`require`: the fields present;
- :func:`check_shear`: a ``shear.nc``'s ``seed`` (an integer >= 1) and ``config_hash``;
- :func:`check_analysis`: an ``analysis.nc`` (or an analysed record, read as one): the above plus
  ``analysis_hash``, ``status`` (:data:`STATUSES`), ``reason``, ``event_frame`` (-1 when skipped, a frame
  0 .. n_frames - 2 of the trajectory when ok: the drop is PE(t+1) - PE(t)) and ``n_events_qualifying`` >= 0;
- :func:`check_record`: a record (``records.dir/seed<K>[.simulation].nc``): the above plus ``record_stage``
  (:data:`RECORD_STAGES`), ``config`` (the job configuration, JSON), whose hashes must be the recorded
  ``config_hash`` and ``analysis_hash``, and a seed that is the one of the file name;
- :func:`check_finite`: a series a reader uses holds no NaN or infinity.
"""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path

import numpy as np

#: the outcomes of a system's analysis (analysis.nc ``status``)
STATUSES = ("ok", "skipped")

#: the stages of a record (``record_stage``)
RECORD_STAGES = ("simulation", "analysis")

#: what to do with a file whose identity is missing or wrong
REMEDY = ("it is not a file of a jampy run as written (edited, copied or of another program): delete it and rerun "
          "the rule that writes it")


class IdentityError(ValueError):
    """A file whose identity or provenance fields are missing or wrong; the message names file and field."""


def require(path, attrs: dict, names) -> None:
    """Refuse a file whose global attributes ``attrs`` lack one of ``names``."""
    missing = [n for n in names if n not in attrs]
    if missing:
        raise IdentityError(f"{path}: no global attribute {missing[0]!r}"
                            + (f" (nor {', '.join(repr(m) for m in missing[1:])})" if len(missing) > 1 else "")
                            + f"; {REMEDY}")


def integer(path, attrs: dict, name: str, lowest: int, highest: int | None = None) -> int:
    """The integer attribute ``name`` of ``attrs``, refused unless it is an integer in ``lowest .. highest``."""
    value = attrs[name]
    if isinstance(value, (bool,)) or not isinstance(value, (numbers.Integral, numbers.Real)) or \
            not math.isfinite(float(value)) or float(value) != int(value):
        raise IdentityError(f"{path}: global attribute {name!r} is {value!r}, not an integer; {REMEDY}")
    value = int(value)
    if value < lowest or (highest is not None and value > highest):
        span = f">= {lowest}" if highest is None else f"in {lowest} .. {highest}"
        raise IdentityError(f"{path}: global attribute {name!r} is {value}, it must be {span}; {REMEDY}")
    return value


def text(path, attrs: dict, name: str, allowed=None, nonempty: bool = True) -> str:
    """The text attribute ``name`` of ``attrs``, refused unless it is text (non-empty with ``nonempty``) and,
    with ``allowed``, one of those values."""
    value = attrs[name]
    if not isinstance(value, str) or (nonempty and not value.strip()):
        raise IdentityError(f"{path}: global attribute {name!r} is {value!r}, not a {'non-empty ' if nonempty else ''}"
                            f"text; {REMEDY}")
    if allowed is not None and value not in allowed:
        raise IdentityError(f"{path}: global attribute {name!r} is {value!r}, not one of {', '.join(allowed)}; "
                            f"{REMEDY}")
    return value


def check_shear(path, attrs: dict) -> None:
    """A ``shear.nc``'s identity: ``seed`` (integer >= 1) and ``config_hash`` present and well formed."""
    require(path, attrs, ("seed", "config_hash"))
    integer(path, attrs, "seed", 1)
    text(path, attrs, "config_hash")


def check_analysis(path, attrs: dict, n_frames: int | None = None) -> None:
    """An ``analysis.nc``'s identity and outcome (module docstring); ``n_frames``: its series' frames."""
    require(path, attrs, ("seed", "config_hash", "analysis_hash", "status", "reason", "event_frame",
                          "n_events_qualifying"))
    integer(path, attrs, "seed", 1)
    text(path, attrs, "config_hash")
    text(path, attrs, "analysis_hash")
    status = text(path, attrs, "status", STATUSES)
    text(path, attrs, "reason", nonempty=False)
    integer(path, attrs, "n_events_qualifying", 0)
    if status == "skipped":
        integer(path, attrs, "event_frame", -1, -1)
    else:
        integer(path, attrs, "event_frame", 0, None if n_frames is None else n_frames - 2)
    if "analysis_config" in attrs:
        from jampy import config as jconfig

        try:
            ident = json.loads(attrs["analysis_config"])
        except (TypeError, ValueError):
            raise IdentityError(f"{path}: global attribute 'analysis_config' is not JSON; {REMEDY}") from None
        if jconfig.config_hash({"analysis": ident}) != str(attrs["analysis_hash"]):
            raise IdentityError(f"{path}: global attribute 'analysis_hash' {attrs['analysis_hash']} is not the hash "
                                f"of its analysis_config ({jconfig.config_hash({'analysis': ident})}); {REMEDY}")


def check_record(path, attrs: dict, n_frames: int) -> None:
    """A record's identity (module docstring); ``n_frames``: the frames of its shear series."""
    from jampy import config as jconfig
    from jampy.io.paths import seed_of

    require(path, attrs, ("record_stage", "seed", "config_hash", "analysis_hash", "config", "status", "reason",
                          "event_frame", "n_events_qualifying", "n_atoms"))
    stage = text(path, attrs, "record_stage", RECORD_STAGES)
    seed = integer(path, attrs, "seed", 1)
    integer(path, attrs, "n_atoms", 1)
    name = Path(path).name
    named = seed_of(name, ".nc") if stage == "analysis" else seed_of(name, ".simulation.nc")
    if named is None and name.startswith("seed"):
        named = seed_of(name.split(".", 1)[0])
    if named is not None and named != seed:
        raise IdentityError(f"{path}: the record of seed {seed} under the name of seed {named} (a copied file?); "
                            f"{REMEDY}")
    if stage == "analysis":
        require(path, attrs, ("analysis_config",))
    check_analysis(path, attrs, n_frames)
    try:
        # the hashes are of the configuration with its defaults (and the implicit values of keys it predates)
        cfg = jconfig.validate(jconfig.with_implicit(json.loads(attrs["config"])))
    except (TypeError, ValueError) as exc:
        raise IdentityError(f"{path}: global attribute 'config' is not a valid configuration "
                            f"({' '.join(str(exc).split())[:200]}); {REMEDY}") from None
    for key, want in (("config_hash", jconfig.simulation_hash(cfg)), ("analysis_hash", jconfig.analysis_hash(cfg))):
        if str(attrs[key]) != want:
            raise IdentityError(f"{path}: global attribute {key!r} {attrs[key]} is not the hash of the record's "
                                f"configuration ({want}); {REMEDY}")


def check_finite(path, name: str, values, *, index: str = "index") -> None:
    """Refuse a series ``values`` (variable ``name`` of the file ``path``) with a NaN or an infinity, naming the
    first such entry (``index``: what its position is called, e.g. "frame")."""
    v = np.ma.filled(np.ma.asarray(values, dtype=float), np.nan)
    bad = np.flatnonzero(~np.isfinite(v.reshape(-1)))
    if len(bad):
        at = np.unravel_index(bad[0], v.shape)
        where = at[0] if len(at) == 1 else tuple(int(i) for i in at)
        raise IdentityError(f"{path}: variable {name!r} is {v.reshape(-1)[bad[0]]} at {index} {where}"
                            f"{f' ({len(bad)} entries not finite)' if len(bad) > 1 else ''}: the file is damaged or "
                            "was edited; delete it and rerun the rule that writes it")
