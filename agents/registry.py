"""The shipped (pretrained) agents: ``agents/pretrained/<name>.{npz,json}`` (+ ``.zip``).

Each name is a stem in :data:`PRETRAINED_DIR`: ``<name>.npz`` and ``<name>.json`` are the
torch-free policy (:mod:`agents.numpy_policy`), ``<name>.zip`` the SB3 model kept beside it
for fine-tuning. A flat stem, like a training run's ``best.*`` and ``final.*``, so that one
loader reads all of them.
"""

from __future__ import annotations

from pathlib import Path

from .numpy_policy import NumpyPolicy, load_policy, policy_files_exist, stem_of

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
DEFAULT_PRETRAINED = "residual_madrc"
"""Name of the agent :func:`load_pretrained` returns without a name."""
PRETRAINED_STEM = DEFAULT_PRETRAINED  # the name before several agents were shipped


def available_pretrained() -> tuple[str, ...]:
    """Names of the shipped agents (those with both ``.npz`` and ``.json``), sorted."""
    if not PRETRAINED_DIR.is_dir():
        return ()
    return tuple(sorted(p.stem for p in PRETRAINED_DIR.glob("*.npz")
                        if p.with_suffix(".json").is_file()))


def pretrained_stem(name: str | None = None) -> Path:
    """The stem of the shipped agent ``name`` (default :data:`DEFAULT_PRETRAINED`); raises
    ValueError listing the available names if there is none of that name."""
    name = DEFAULT_PRETRAINED if name is None else name
    names = available_pretrained()
    if not isinstance(name, str) or name not in names:
        raise ValueError(f"pretrained agent name = {name!r} is not shipped; available: "
                         f"{list(names)} (a saved agent elsewhere: "
                         "agents.load_policy(path))")
    return PRETRAINED_DIR / name


def load_pretrained(name: str | None = None) -> NumpyPolicy:
    """The shipped agent ``name`` (default :data:`DEFAULT_PRETRAINED`) as a numpy policy with
    SB3's ``predict``, ``env_kwargs`` and ``metadata``; needs neither torch nor SB3."""
    return load_policy(pretrained_stem(name))


def pretrained_available(name: str | Path | None = None) -> bool:
    """True if the shipped agent ``name`` exists (default: the default one); a path (a
    ``Path``, or a string with a folder or a file suffix) is checked as a stem."""
    if name is None or (isinstance(name, str) and Path(name).name == name
                        and stem_of(name) == Path(name)):
        return (DEFAULT_PRETRAINED if name is None else name) in available_pretrained()
    return policy_files_exist(name)


def resolve_policy(name_or_path: str | Path | None = None) -> tuple[NumpyPolicy, str]:
    """(policy, label) for a shipped agent's name (default :data:`DEFAULT_PRETRAINED`) or the
    stem / file of an exported agent (what the CLIs accept)."""
    if name_or_path is None or str(name_or_path) in available_pretrained():
        name = DEFAULT_PRETRAINED if name_or_path is None else str(name_or_path)
        return load_pretrained(name), f"shipped agent {name}"
    stem = stem_of(name_or_path)
    if policy_files_exist(stem):
        return load_policy(stem), f"agent {stem}"
    if stem.with_suffix(".zip").is_file():
        raise FileNotFoundError(f"{stem}: an SB3 agent without its numpy export ({stem}.npz); "
                                f"convert it with python -m agents.export {stem}")
    raise ValueError(f"agent = {str(name_or_path)!r} is neither a shipped agent "
                     f"{list(available_pretrained())} nor a saved agent's stem or file")
