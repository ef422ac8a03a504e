"""A co-simulation system as data: which FMUs, how outputs wire to inputs, the Gauss-Seidel
order and per-FMU parameters, read from a small TOML file (harness/configs/paper.toml) or an
SSP package (harness/ssp.py)."""
from dataclasses import dataclass, field
from pathlib import Path
import tomllib

from harness.master import CosimError

ROOT = Path(__file__).resolve().parents[1]
PAPER_CONFIG = ROOT / "harness" / "configs" / "paper.toml"
DIST = ROOT / "dist"


@dataclass
class System:
    fmus: dict                       # instance name -> FMU path
    connections: list                # [((src fmu, output), (dst fmu, input)), ...]
    order: list                      # Gauss-Seidel order of the instance names
    parameters: dict = field(default_factory=dict)    # {(fmu, var): value}


def split_name(text, role):
    fmu, dot, var = str(text).partition(".")
    if not dot or not fmu or not var:
        raise CosimError(f"{role}: {text!r} is not of the form fmu.variable")
    return fmu, var


def load_config(path=PAPER_CONFIG, dist=DIST):
    """Read a system file; FMU paths without a folder are resolved in `dist`, and our own FMUs
    are built there first when missing or stale.  An .ssp package is read by harness.ssp
    (its FMUs are those it holds)."""
    path = Path(path)
    if path.suffix.lower() == ".ssp":
        from harness.ssp import load_ssp

        return load_ssp(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise CosimError(f"cannot read config {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CosimError(f"config {path} is not valid TOML: {exc}") from None
    if not isinstance(data.get("fmus"), dict) or not data["fmus"]:
        raise CosimError(f"config {path}: needs a [fmus] table naming at least one FMU")
    fmus = {name: resolve_fmu(str(file), path.parent, Path(dist))
            for name, file in data["fmus"].items()}
    build_own_fmus(fmus.values(), Path(dist))
    for fmu in fmus.values():
        if not fmu.is_file():
            raise CosimError(f"FMU file not found: {fmu}")
    connections = []
    for i, item in enumerate(data.get("connections", [])):
        role = f"config {path}, connection {i + 1}"
        if not isinstance(item, dict) or set(item) != {"from", "to"}:
            raise CosimError(f"{role}: needs exactly 'from' and 'to'")
        connections.append((split_name(item["from"], role), split_name(item["to"], role)))
    order = list(data.get("order", fmus))
    if sorted(order) != sorted(fmus):
        raise CosimError(f"config {path}: order {order} must list each FMU once: {list(fmus)}")
    parameters = {}
    for fmu, values in data.get("parameters", {}).items():
        if not isinstance(values, dict):
            raise CosimError(f"config {path}: [parameters.{fmu}] must be a table")
        for var, value in values.items():
            parameters[(fmu, var)] = float(value)
    return System(fmus, connections, order, parameters)


def resolve_fmu(file, config_dir, dist):
    """A bare file name is looked up in dist, a path relative to the config file."""
    if "/" not in file and "\\" not in file:
        return dist / file
    return (config_dir / file).resolve()


def build_own_fmus(paths, dist):
    """Build this project's FMUs into dist when the system uses them from there."""
    import build_fmu

    own = {dist / f"{model}.fmu" for model in build_fmu.FMUS.values()}
    if own & set(paths):
        try:
            build_fmu.build_all(dist, report_current=False)
        except Exception as exc:    # noqa: BLE001 -- any build failure, told to the user
            raise CosimError(f"building the FMUs into {dist} failed: {exc}") from None
