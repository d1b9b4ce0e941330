"""Configuration: schema validation, defaults, derived quantities, provenance.

The workflow's whole configuration is one YAML file (``config.yaml``),
validated against ``jampy/schema/config.schema.yaml`` before any job runs.
Errors name the key (dotted path) and say what is wrong.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from functools import cache
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import yaml

SIMULATION_SECTIONS = ("system", "compression", "shear", "fire", "table")
#: the sections that determine a jammed packing (the prepare and jam stages): the simulation ones but the shear
PACKING_SECTIONS = tuple(s for s in SIMULATION_SECTIONS if s != "shear")
#: system keys that choose the ensemble, not a system: per-system jobs never see them
ENSEMBLE_SYSTEM_KEYS = ("n_systems", "seed_start")
#: keys that may change in an existing run: they do not change any computed system
ENSEMBLE_KEYS = tuple(f"system.{k}" for k in ENSEMBLE_SYSTEM_KEYS)
#: what a per-system analysis job receives (its Snakemake params); simulation jobs get
#: ``("run_name", *SIMULATION_SECTIONS)``
JOB_SECTIONS = ("run_name", *SIMULATION_SECTIONS, "analysis")
#: keys that never change a computed result, left out of the jobs' params: the ensemble
#: keys (which systems exist), the MPI rank count (passed to LAMMPS as the rule's threads), the records'
#: keys and the report's figure formats (the report rule alone redraws its figures when they change)
NON_RESULT_KEYS = (*ENSEMBLE_KEYS, "lammps.mpi_ranks", "records.enabled", "records.dir", "records.packings",
                   "records.league", "report.formats")


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


@cache
def schema() -> dict:
    """The JSON schema of config.yaml (as a dict)."""
    text = resources.files("jampy").joinpath("schema/config.schema.yaml").read_text()
    return yaml.safe_load(text)


def _key(path) -> str:
    return ".".join(str(p) for p in path) or "<top level>"


def _fill_defaults(instance: dict, sch: dict) -> None:
    for name, sub in sch.get("properties", {}).items():
        if name not in instance and "default" in sub:
            instance[name] = copy.deepcopy(sub["default"])
        if isinstance(instance.get(name), dict) and sub.get("type") == "object" and "properties" in sub:
            _fill_defaults(instance[name], sub)


def _strict_integer(checker, instance) -> bool:
    """JSON Schema's "integer" accepts 48.0; a particle count or a seed must be a true int."""
    return isinstance(instance, int) and not isinstance(instance, bool)


def _finite_number(checker, instance) -> bool:
    """JSON Schema's "number" accepts NaN and +-inf (YAML's .nan, .inf); no key of jampy means them."""
    return isinstance(instance, (int, float)) and not isinstance(instance, bool) and math.isfinite(instance)


_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
        {"integer": _strict_integer, "number": _finite_number}),
)


def _type_message(err) -> str:
    """A type error in words a user can act on (NaN, inf, a number YAML read as a string)."""
    x = err.instance
    if isinstance(x, float) and not math.isfinite(x):
        return f"{x} is not allowed: give a finite number"
    if isinstance(x, str):
        try:
            float(x)
        except ValueError:
            return err.message
        if "e" not in x.lower():
            return err.message
        if math.isfinite(float(x)):
            return f"{x!r} was read as a string (YAML 1.1 needs a dot in the mantissa): write {_yaml_float(x)}"
        return f"{x!r} is not allowed: give a finite number"
    return err.message


def _yaml_float(text: str) -> str:
    m, _, e = text.lower().partition("e")
    return f"{m if '.' in m else m + '.0'}e{e}" if e else text


def _schema_errors(cfg: dict) -> list[str]:
    validator = _Validator(schema())
    msgs = []
    for err in sorted(validator.iter_errors(cfg), key=lambda e: list(e.absolute_path)):
        path = list(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            extra = sorted(set(err.instance) - set(allowed))
            for k in extra:
                msgs.append(f"config key '{_key(path + [k])}': unknown key (allowed here: {', '.join(allowed)})")
        elif err.validator == "required":
            msgs.append(f"config key '{_key(path)}': {err.message}")
        elif err.validator == "type":
            msgs.append(f"config key '{_key(path)}': {_type_message(err)}")
        elif err.validator == "uniqueItems":
            msgs.append(f"config key '{_key(path)}': {err.instance} lists an entry twice")
        elif err.validator == "maxLength" and path == ["run_name"]:
            msgs.append(f"config key 'run_name': {len(err.instance)} characters, at most {err.validator_value} (it "
                        "names the folder results/<run_name>, and file systems limit a name's length)")
        elif err.validator == "pattern" and path == ["run_name"]:
            msgs.append(f"config key 'run_name': {err.instance!r} must start with a letter or digit and contain only "
                        "letters, digits, '_', '.' and '-' (it names the folder results/<run_name>)")
        else:
            msgs.append(f"config key '{_key(path)}': {err.message}")
    return msgs


def _semantic_errors(cfg: dict) -> list[str]:
    msgs = []
    sysc, sh, tab = cfg["system"], cfg["shear"], cfg["table"]
    n = sysc["n_particles"]
    if n % 2:
        msgs.append(f"config key 'system.n_particles': {n} is odd; N must be even (half small, half large disks)")
    d1, d2 = sysc["diameters"]
    if d1 > d2:
        msgs.append(f"config key 'system.diameters': {sysc['diameters']} must list the small diameter first")
    msgs += _formats_errors(cfg.get("report", {}).get("formats", ["png"]))
    if sh["gamma_final"] < sh["dgamma"]:
        msgs.append(
            f"config key 'shear.gamma_final': {sh['gamma_final']} is smaller than shear.dgamma = {sh['dgamma']}"
        )
    else:
        ratio = sh["gamma_final"] / sh["dgamma"]
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            msgs.append(
                f"config key 'shear.gamma_final': {sh['gamma_final']} is not a whole number of strain steps "
                f"dgamma = {sh['dgamma']} (ratio {ratio:.6g})"
            )
    r_inner = tab["r_min_fraction"] * max(d1, d2)
    if sysc["min_separation"] <= r_inner:
        msgs.append(
            f"config key 'system.min_separation': {sysc['min_separation']} must exceed the table's inner distance "
            f"table.r_min_fraction * d_large = {r_inner:g}, or LAMMPS stops with 'Pair distance < table inner cutoff'"
        )
    if cfg["compression"]["p_target"] <= 0:
        msgs.append("config key 'compression.p_target': must be positive")
    if sysc["phi_initial"] + cfg["compression"]["dphi"] >= 1:
        msgs.append(f"config key 'compression.dphi': phi_initial {sysc['phi_initial']} + dphi "
                    f"{cfg['compression']['dphi']} reaches area fraction 1")
    du = cfg["compression"].get("dphi_unjammed")
    if du is not None and sysc["phi_initial"] + du >= 1:
        msgs.append(f"config key 'compression.dphi_unjammed': phi_initial {sysc['phi_initial']} + dphi_unjammed "
                    f"{du} reaches area fraction 1")
    if du is not None and du < cfg["compression"]["dphi"]:
        msgs.append(f"config key 'compression.dphi_unjammed': {du} is smaller than compression.dphi "
                    f"{cfg['compression']['dphi']} (it is meant to speed up the unjammed regime)")
    fire = cfg["fire"]
    if fire["tmin"] >= 1:
        msgs.append(f"config key 'fire.tmin': {fire['tmin']} must be < 1 (a fraction of the initial time step)")
    msgs += _records_dir_errors(cfg.get("records", {}))
    return msgs


def _records_dir_errors(rec: dict) -> list[str]:
    """records.dir and records.packings outside results/ (git ignores results/; the records are committed)."""
    results = Path("results").resolve()
    msgs = []
    for key in ("dir", "packings"):
        value = rec.get(key)
        if not value:
            continue
        where = Path(value).resolve()
        if where == results or results in where.parents:
            msgs.append(f"config key 'records.{key}': {value} is inside results/, which git ignores; the records "
                        "and kept packings are meant to be committed: give a folder outside results/ (e.g. "
                        "reproduction)")
    return msgs


def _formats_errors(fmts) -> list[str]:
    """report.formats: png among them, and only formats the installed matplotlib writes (imported only then)."""
    msgs = []
    if "png" not in fmts:
        msgs.append(f"config key 'report.formats': {fmts} must include png (report.md and snakemake --report show "
                    "the PNGs)")
    if set(fmts) - {"png", "pdf"}:
        from matplotlib.backend_bases import FigureCanvasBase

        known = FigureCanvasBase.get_supported_filetypes()
        bad = [f for f in fmts if f not in known]
        if bad:
            msgs.append(f"config key 'report.formats': {bad} are not formats matplotlib writes (it writes "
                        f"{sorted(known)})")
    return msgs


def _analysis_errors(a: dict, cfg: dict) -> list[str]:
    """Checks of the ``analysis`` section that relate keys (the schema checks each key alone)."""
    msgs = []
    bad = [t for t in a["T_report"] if not 1 <= t <= a["T_max"]]
    if bad:
        msgs.append(f"config key 'analysis.T_report': {bad} outside 1 .. analysis.T_max = {a['T_max']}")
    n = cfg.get("system", {}).get("n_particles")
    if n is not None and a["n_rearrangers"] > n:
        msgs.append(f"config key 'analysis.n_rearrangers': {a['n_rearrangers']} exceeds N = {n}")
    if n is not None and 2 * a["n_extreme"] > n:
        msgs.append(f"config key 'analysis.n_extreme': 2 x {a['n_extreme']} (highest and lowest) exceeds N = {n}")
    if n is not None and a["n_lowest"] + 2 > 2 * n:
        msgs.append(f"config key 'analysis.n_lowest': {a['n_lowest']} + 2 translations exceed the 2N = {2 * n} modes")
    lg = a.get("league", {})
    if n is not None and lg.get("soft_spot_modes", 0) + 2 > 2 * n:
        msgs.append(f"config key 'analysis.league.soft_spot_modes': {lg['soft_spot_modes']} + 2 translations "
                    f"exceed the 2N = {2 * n} modes")
    if lg and lg["softness_mu_max"] < 0.5:
        msgs.append(f"config key 'analysis.league.softness_mu_max': {lg['softness_mu_max']} is below the first "
                    "radius of the structure functions, mu = 0.5")
    sh = cfg.get("shear", {})
    if "gamma_final" in sh and a["window"] > sh["gamma_final"]:
        msgs.append(f"config key 'analysis.window': {a['window']} exceeds shear.gamma_final = {sh['gamma_final']}: "
                    "no event can have a window that long")
    if "dgamma" in sh:
        n_snap = int(a["window"] / (sh["dgamma"] * a["window_stride"]) * (1 + 1e-9)) + 1
        if n_snap < a["min_window_snapshots"]:
            msgs.append(f"config key 'analysis.min_window_snapshots': {a['min_window_snapshots']} exceeds the "
                        f"{n_snap} snapshots a full window holds (analysis.window {a['window']} / "
                        f"(shear.dgamma {sh['dgamma']} x analysis.window_stride {a['window_stride']}) + 1): "
                        "every system would be skipped")
    d = cfg.get("system", {}).get("diameters")
    if d and a["d2min_cutoff"] <= max(d):
        msgs.append(f"config key 'analysis.d2min_cutoff': {a['d2min_cutoff']} must exceed the largest contact "
                    f"distance {max(d)} (system.diameters), or touching particles are not D2min neighbours")
    return msgs


def validate(cfg: dict, ensemble: bool = False) -> dict:
    """Validate a configuration and return a copy with all defaults filled in.

    ``ensemble=True`` (the Snakefile) also requires ``system.n_systems``; the
    per-system jobs get the configuration without it (so that growing the
    ensemble does not rerun the systems already computed).

    Raises
    ------
    ConfigError
        Listing every problem, each naming its key.
    """
    if not isinstance(cfg, dict):
        raise ConfigError(f"the configuration must be a mapping, got {type(cfg).__name__}")
    cfg = copy.deepcopy(cfg)
    msgs = _schema_errors(cfg)
    if not msgs:
        _fill_defaults(cfg, schema())
        msgs = _semantic_errors(cfg)
        if ensemble and "n_systems" not in cfg["system"]:
            msgs.append("config key 'system.n_systems': required (the number of systems in the ensemble)")
    if not msgs:
        msgs = _analysis_errors(cfg["analysis"], cfg)
    if msgs:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(msgs))
    return cfg


_PY_TYPES = {"integer": int, "number": float, "boolean": bool, "string": str, "array": tuple}


def _leaf_type(sub: dict):
    t = sub.get("type")
    types = [t] if isinstance(t, str) else list(t or [])
    py = [_PY_TYPES[x] for x in types if x in _PY_TYPES] or [str]  # an enum without a type: its values are strings
    return py[0] | None if "null" in types or "default" not in sub else py[0]


def _settings_class(name: str, sch: dict) -> type:
    """A frozen dataclass with one field per property of the object schema ``sch`` (nested objects nested)."""
    fields = []
    for key, sub in sch.get("properties", {}).items():
        if sub.get("type") == "object" and "properties" in sub:
            fields.append((key, _settings_class(f"{name}_{key}", sub)))
        else:
            fields.append((key, _leaf_type(sub)))
    cls = dataclasses.make_dataclass(name.title().replace("_", "") + "Settings", fields, frozen=True,
                                     namespace={"__doc__": sch.get("description") or f"Settings of '{name}'.",
                                                "as_dict": lambda self: _settings_dict(self)})
    cls.__module__ = __name__
    return cls


def _settings_dict(obj):
    if dataclasses.is_dataclass(obj):
        return {f.name: _settings_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    return list(obj) if isinstance(obj, tuple) else obj


@cache
def settings_class() -> type:
    """The class of :func:`settings`, generated once from the schema: a section per object, a field per key."""
    return _settings_class("config", schema())


def _build(cls, sch: dict, values: dict):
    kw, types = {}, {f.name: f.type for f in dataclasses.fields(cls)}
    for key, sub in sch.get("properties", {}).items():
        if sub.get("type") == "object" and "properties" in sub:
            sec = dict(values.get(key) or {})
            _fill_defaults(sec, sub)
            kw[key] = _build(types[key], sub, sec)
        else:
            v = values.get(key, sub.get("default"))
            kw[key] = tuple(v) if isinstance(v, list) else v
    return cls(**kw)


def settings(cfg: dict):
    """The validated configuration as frozen dataclasses: ``settings(cfg).analysis.T_max``.

    The schema is the one source of every default: :func:`validate` fills them into ``cfg``, and a
    section or key a job's configuration leaves out (a per-system job has no ``system.n_systems``)
    takes its schema default here (``None`` where the schema has none). Lists become tuples.
    ``settings(cfg).as_dict()`` gives the nested dict back (lists again).

    Parameters
    ----------
    cfg : dict
        A configuration returned by :func:`validate` (or :func:`load`).
    """
    if dataclasses.is_dataclass(cfg):
        return cfg
    return _build(settings_class(), schema(), cfg)


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with a key given twice (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue  # an unhashable key: PyYAML's own error names it
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first given on line {seen[key] + 1}; YAML would keep "
                        "the last silently)", key_node.start_mark)
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def load_yaml_text(text: str):
    """Parse YAML text as every jampy configuration is parsed: safely, a key given twice refused."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)


def read_yaml(path) -> dict:
    """Parse one YAML configuration file; errors name the file, line and column (a key given twice is one)."""
    path = Path(path)
    try:
        raw = load_yaml_text(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"configuration file {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"configuration file {path} is a folder") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (byte {exc.start} is not UTF-8): give a YAML configuration "
                          "file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}: not valid YAML: {problem}") from None
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: the configuration must be a mapping of keys, got {type(raw).__name__}")
    return raw


def merge(base: dict, over: dict) -> dict:
    """``over`` merged into ``base`` recursively (what Snakemake does with --configfile)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load(path, *more, base=None, ensemble: bool = False) -> dict:
    """Read, merge and validate configuration files.

    ``path`` and ``more`` are merged in order over ``base`` (a file, e.g. the
    repository's config.yaml, as Snakemake merges ``--configfile`` files over
    the Snakefile's ``configfile:``); errors name the file (and line).
    """
    files = ([base] if base else []) + [path, *more]
    raw = {}
    for f in files:
        raw = merge(raw, read_yaml(f))
    missing = [k for k in schema().get("required", []) if k not in raw]
    if missing:  # an overlay (tests/config/tiny.yaml, config/paper.yaml) read without the configuration under it
        raise ConfigError(f"{' + '.join(str(f) for f in files)}: no section {', '.join(missing)}: a file that sets "
                          f"only some keys is an overlay, merged over a full configuration: give config.yaml first "
                          f"(jampy validate config.yaml FILE; snakemake --configfile FILE merges it over ./config.yaml)")
    try:
        return validate(raw, ensemble=ensemble)
    except ConfigError as exc:
        raise ConfigError(f"{' + '.join(str(f) for f in files)}: {exc}") from None


def seeds(cfg: dict) -> list[int]:
    """The system seeds of the ensemble."""
    if "n_systems" not in cfg["system"]:
        raise ConfigError("config key 'system.n_systems': required (the number of systems in the ensemble)")
    s0 = cfg["system"]["seed_start"]
    return list(range(s0, s0 + cfg["system"]["n_systems"]))


def builds_league(cfg: dict) -> bool:
    """Whether the workflow builds the league table: ``records.league`` in a records run (whose
    ``analysis.league.enabled`` is part of the records' analysis hash and ignored), else
    ``analysis.league.enabled``."""
    S = settings(cfg)  # a job's configuration may leave a section out: the schema default then
    return bool(S.records.league if S.records.enabled else S.analysis.league.enabled)


def lammps_seeds(seed: int) -> tuple[int, int]:
    """Two independent LAMMPS RNG seeds (positions, types) derived from a system seed.

    LAMMPS wants seeds in [1, 9e8] (its Marsaglia generator, used by set type/ratio); consecutive
    system seeds must not give overlapping streams, hence a SeedSequence hash.
    """
    state = np.random.SeedSequence([int(seed), 0x6A616D]).generate_state(2, dtype=np.uint32)
    return tuple(int(x % 900_000_000) + 1 for x in state)


def per_system(cfg: dict) -> dict:
    """The configuration a per-system job sees: without the ensemble keys n_systems, seed_start."""
    out = dict(cfg)
    out["system"] = {k: v for k, v in cfg["system"].items() if k not in ENSEMBLE_SYSTEM_KEYS}
    return out


def n_window_chunks(cfg: dict) -> int:
    """Number of analyse_window jobs per system (``analysis.frames_per_job`` > 0), fixed before any job runs.

    A bound on the frames a system's windows can hold (one window of ``window / (dgamma x
    window_stride) + 1`` snapshots, every frame with ``analysis.every_event``) divided by the
    frames per job; chunks past the frames a system turns out to have are written empty.
    """
    a, sh = cfg["analysis"], cfg["shear"]
    if not a["frames_per_job"]:
        return 0
    n_frames = int(round(sh["gamma_final"] / sh["dgamma"])) + 1
    n_window = min(n_frames, int(a["window"] / (sh["dgamma"] * a["window_stride"]) * (1 + 1e-9)) + 1)
    bound = n_frames if a["every_event"] else n_window
    return -(-bound // a["frames_per_job"])


@cache
def omitted_at_default() -> dict:
    """Keys marked ``x-omit-at-default`` in the schema (added after runs existed, whose default is the
    behaviour before them): dotted key -> default. At their default they are left out of the jobs'
    params and of the saved-configuration comparison, so upgrading jampy reruns nothing."""
    return _marked("x-omit-at-default")


@cache
def implicit_in_identity() -> dict:
    """Keys marked ``x-omit-at: VALUE`` in the schema (added after runs existed, with a default other than the
    behaviour before them, which is VALUE): dotted key -> VALUE. At VALUE they are left out of the analysis
    identity (:func:`analysis_identity`), so that an analysis without the key and one with it at VALUE have the
    same hash; jobs are given them (their default is not VALUE)."""
    return _marked("x-omit-at")


def with_implicit(stored: dict) -> dict:
    """A configuration stored in a file (a record's or analysis.nc's ``config``) with every
    :func:`implicit_in_identity` key it lacks set to its implicit value: the file was written by a jampy without
    that key, which computed that value. Validate the result, not ``stored``, where its hashes are checked."""
    out = copy.deepcopy(stored)
    for key, value in implicit_in_identity().items():
        *head, last = key.split(".")
        d = out
        for part in head:
            d = d.setdefault(part, {}) if isinstance(d, dict) else None
            if d is None:
                break
        if isinstance(d, dict) and last not in d:
            d[last] = value
    return out


def _marked(mark: str) -> dict:
    out = {}

    def walk(sch, prefix):
        for name, sub in sch.get("properties", {}).items():
            if mark in sub:
                out[prefix + name] = sub.get("default") if mark == "x-omit-at-default" else sub[mark]
            if sub.get("type") == "object":
                walk(sub, prefix + name + ".")

    walk(schema(), "")
    return out


def without_defaulted(cfg: dict) -> dict:
    """``cfg`` without the :func:`omitted_at_default` keys that are at their default."""
    out = copy.deepcopy(cfg)
    for key, default in omitted_at_default().items():
        *head, last = key.split(".")
        d = out
        for part in head:
            d = d.get(part, {}) if isinstance(d, dict) else {}
        if isinstance(d, dict) and last in d and d[last] == default:
            del d[last]
    return out


def job_config(cfg: dict, sections=None) -> dict:
    """What a job is given (and what Snakemake compares to decide a rerun): ``sections`` of ``cfg``
    (default :data:`JOB_SECTIONS`) without the :data:`NON_RESULT_KEYS` and without the
    :func:`omitted_at_default` keys at their default (the jobs fill those in again)."""
    cfg = without_defaulted(cfg)
    part = {k: cfg[k] for k in (sections or JOB_SECTIONS) if k in cfg}
    out = {}
    for sec, val in part.items():
        if isinstance(val, dict):
            out[sec] = {k: v for k, v in val.items() if f"{sec}.{k}" not in NON_RESULT_KEYS}
        else:
            out[sec] = val
    return out


def canonical_json(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def config_hash(cfg: dict, sections=None) -> str:
    """SHA-256 (first 12 hex digits) of the canonical JSON of the given sections."""
    part = cfg if sections is None else {k: cfg.get(k) for k in sections}
    return hashlib.sha256(canonical_json(part).encode()).hexdigest()[:12]


def simulation_hash(cfg: dict) -> str:
    """Hash of what determines the simulated systems: the simulation sections
    without the ensemble keys (recorded in every shear.nc as ``config_hash``)."""
    return config_hash(per_system(cfg), sections=SIMULATION_SECTIONS)


def packing_hash(cfg: dict) -> str:
    """Hash of what determines a jammed packing (:data:`PACKING_SECTIONS`, without the ensemble keys): a kept
    packing (``jampy pack``) serves every run that agrees on it, whatever its shear keys."""
    return config_hash(per_system(cfg), sections=PACKING_SECTIONS)


#: analysis keys outside the analysis hash: how the window is split into jobs, and the step cap of the frame t flow
#: check (its verdict is an attribute of its own, ``frame_t_flow``, written with the cap it had; every other result
#: is the same with any cap), so records of earlier analyses stay this configuration's
ANALYSIS_NON_IDENTITY = ("frames_per_job", "flow_check_steps")


def analysis_identity(cfg: dict) -> dict:
    """The analysis keys that change a result: the job's analysis section without :data:`ANALYSIS_NON_IDENTITY`
    (how the work is split; the frame t flow check, which adds its own attributes and its step cap with them)
    and without the :func:`implicit_in_identity` keys at their implicit value.
    Recorded in every analysis.nc (``analysis_config``)."""
    a = job_config(cfg, ("analysis",)).get("analysis", {})
    implicit = {k.split(".", 1)[1]: v for k, v in implicit_in_identity().items() if k.startswith("analysis.")}
    return {k: v for k, v in a.items()
            if k not in ANALYSIS_NON_IDENTITY and not (k in implicit and v == implicit[k])}


def analysis_hash(cfg: dict) -> str:
    """Hash of :func:`analysis_identity` (``analysis_hash`` of analysis.nc and of the records)."""
    return config_hash({"analysis": analysis_identity(cfg)})


def identity_diffs(old: dict, new: dict) -> list[str]:
    """``key: old -> new`` for every leaf that differs between two (nested) configuration dicts."""
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k, "(absent)"), new.get(k, "(absent)")
        if isinstance(a, dict) or isinstance(b, dict):  # a section one side lacks: name its leaves
            a, b = (a if isinstance(a, dict) else {}), (b if isinstance(b, dict) else {})
            out += [f"{k}.{d}" for d in identity_diffs(a, b)]
        elif a != b:
            out.append(f"{k}: {a} -> {b}")
    return out


def leaf_diffs(old: dict, new: dict, sections) -> list[str]:
    """``"dotted.key: old -> new"`` for every differing leaf of ``sections`` (nested sections recursed)."""
    diffs = []

    def walk(a, b, prefix, top=False):
        if prefix in NON_RESULT_KEYS:
            return
        if isinstance(a, dict) or isinstance(b, dict):
            if top and a is None:  # a section missing from the old file is not a change
                return
            a, b = (a if isinstance(a, dict) else {}), (b if isinstance(b, dict) else {})  # name a new section's leaves
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{prefix}.{k}")
        elif a != b and not (top and a is None):
            diffs.append(f"{prefix}: {a!r} -> {b!r}")

    for sec in sections:
        walk(old.get(sec), new.get(sec), sec, top=True)
    return diffs


def write_resolved(cfg: dict, path) -> None:
    """Write the validated configuration with defaults (the run's provenance)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f"# resolved configuration of run '{cfg['run_name']}' (hash {config_hash(cfg)}), written by jampy\n"
        + yaml.safe_dump(cfg, sort_keys=False)
    )


def key_rows() -> list[dict]:
    """Every configuration key of the schema, in schema order, as the documentation shows it.

    Returns
    -------
    list of dict
        One per key (sections flattened to dotted names): ``key``, ``type`` (the JSON-schema type,
        ``a | b`` for several, ``one of ...`` for an enumeration), ``default`` (``(required)`` where the
        schema has none), ``unit`` (the schema's ``x-unit``: lj units d, eps, tau or ``1``; empty for
        counts, names and switches) and ``meaning`` (the description on one line).
    """
    rows = []

    def kind(sub):
        if "enum" in sub:
            return "one of " + ", ".join(str(v) for v in sub["enum"])
        t = sub.get("type", "")
        return " | ".join(t) if isinstance(t, list) else str(t)

    def walk(sch, prefix):
        for name, sub in sch.get("properties", {}).items():
            key = f"{prefix}{name}"
            if sub.get("type") == "object" and "properties" in sub:
                walk(sub, key + ".")
            else:
                rows.append({"key": key, "type": kind(sub), "default": sub.get("default", "(required)"),
                             "unit": str(sub.get("x-unit", "")),
                             "meaning": " ".join(str(sub.get("description", "")).split())})

    walk(schema(), "")
    return rows


def markdown_table(reference: bool = False) -> str:
    """The configuration keys as a Markdown table: ``jampy config-doc``.

    Parameters
    ----------
    reference : bool
        False: key, default, meaning. True: key, type, default, unit, meaning (the documentation's
        configuration reference, docs/reference/configuration).
    """
    cols = ("key", "type", "default", "unit", "meaning") if reference else ("key", "default", "meaning")
    rows = ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for r in key_rows():
        cells = {"key": f"`{r['key']}`", "type": r["type"], "default": f"`{r['default']}`",
                 "unit": r["unit"], "meaning": r["meaning"]}
        rows.append("| " + " | ".join(str(cells[c]).replace("|", "\\|") if c != "key" else cells[c]
                                      for c in cols) + " |")
    return "\n".join(rows)


# --- numbers given on the command line, checked as the schema checks the configuration's -------------------


def _cli_number(kind: type, bound, strict: bool, name: str):
    """An argparse ``type=``: ``kind`` (int or float), finite, ``> bound`` (``strict``) or ``>= bound``."""
    import argparse
    import math

    what = "an integer" if kind is int else "a number"
    relation = ">" if strict else ">="

    def check(text):
        try:
            value = kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} is not finite")
        if value < bound or (strict and value == bound):
            raise argparse.ArgumentTypeError(f"{text} must be {relation} {bound}")
        return value

    check.__name__ = name
    check.__doc__ = f"{what} {relation} {bound}, for argparse (``type=``)"
    return check


#: argparse ``type=`` validators shared by every subcommand: counts, indices and sizes
positive_int = _cli_number(int, 0, True, "positive_int")
non_negative_int = _cli_number(int, 0, False, "non_negative_int")
positive_float = _cli_number(float, 0, True, "positive_float")
