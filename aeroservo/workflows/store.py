"""A design's work folder: what each stage produced, kept so that a stage failing late loses
nothing and a rerun resumes (issue 21 item 7).

:class:`DesignStore` keeps, under one folder, the open-loop flutter point, each linear model
as it is made, the synthesised law (as a controller file a user can read, and whole for the
rerun) and, when a stage fails, ``failed.json`` naming the stage and the error. A rerun with
the same folder, case and spec takes every stage already kept and goes on from the first that
is not; a different case or spec (another fingerprint) starts afresh. The folder is a local
cache of this program's own results (Python pickles): open only folders you wrote.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from pathlib import Path

from aeroservo.fileio import atomic_write

__all__ = ["DesignStore"]

_MANIFEST = "manifest.json"
_FAILED = "failed.json"


def _rebuild_state_space(A, B, C, D, dt, inputs, outputs, states, name):
    """A python-control state space from its matrices and labels (the pickler's inverse)."""
    import control as ct

    return ct.ss(A, B, C, D, dt, inputs=inputs, outputs=outputs, states=states, name=name)


def _reduce_state_space(sys):
    # python-control 0.10 state spaces hold local lambdas (updfcn, outfcn): pickled by value
    return _rebuild_state_space, (
        sys.A,
        sys.B,
        sys.C,
        sys.D,
        sys.dt,
        list(sys.input_labels),
        list(sys.output_labels),
        list(sys.state_labels),
        sys.name,
    )


def _pickler(stream) -> pickle.Pickler:
    import copyreg

    import control as ct

    pickler = pickle.Pickler(stream, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = copyreg.dispatch_table.copy()
    pickler.dispatch_table[ct.StateSpace] = _reduce_state_space
    return pickler


def _fingerprint(case, spec) -> str:
    from aeroservo.config import case_to_toml

    text = case_to_toml(case) + "\n" + spec.model_dump_json()
    return hashlib.sha256(text.encode()).hexdigest()


def _example_store():
    """A store in a fresh temporary folder (the examples')."""
    import tempfile

    from aeroservo.config import load_case
    from aeroservo.design.spec import load_spec

    return DesignStore(tempfile.mkdtemp(), load_case("goland"), load_spec("velocity-multipoint"))


class DesignStore:
    """The work folder of one design (see the module notes).

    Parameters
    ----------
    folder : path-like
        Created if missing.
    case : WingCase
    spec : DesignSpec
        The resolved spec (its trim the case's); with the case it fingerprints the folder.

    Examples
    --------
    >>> import tempfile
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.workflows.store import DesignStore
    >>> case, spec = load_case("goland"), load_spec("velocity-multipoint")
    >>> folder = tempfile.mkdtemp()
    >>> DesignStore(folder, case, spec).save("open_loop", {"speed_m_s": 166.9})
    >>> again = DesignStore(folder, case, spec)
    >>> again.load("open_loop"), again.resumed
    ({'speed_m_s': 166.9}, ('open_loop',))
    >>> DesignStore(folder, load_case("luton1991"), spec).load("open_loop") is None
    True
    """

    def __init__(self, folder, case, spec):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.fingerprint = _fingerprint(case, spec)
        manifest = self.folder / _MANIFEST
        kept: list = []
        if manifest.is_file():
            try:
                data = json.loads(manifest.read_text())
            except ValueError:
                data = {}
            if data.get("fingerprint") == self.fingerprint:
                kept = [k for k in data.get("kept", []) if (self.folder / f"{k}.pkl").is_file()]
        self._kept = kept
        #: the entries found from an earlier run (what this run resumes from)
        self.resumed = tuple(kept)
        self._write_manifest()

    def _write_manifest(self) -> None:
        text = json.dumps({"fingerprint": self.fingerprint, "kept": self._kept}, indent=1)
        atomic_write(self.folder / _MANIFEST, lambda tmp: tmp.write_text(text))

    def load(self, name: str):
        """The entry ``name`` kept by an earlier stage (or run), or None.

        Examples
        --------
        >>> store = _example_store()   # a fresh folder for goland, velocity-multipoint
        >>> store.load("models") is None
        True
        """
        if name not in self._kept:
            return None
        return pickle.loads((self.folder / f"{name}.pkl").read_bytes())

    def save(self, name: str, value) -> None:
        """Keep ``value`` as the entry ``name`` (written atomically, then listed).

        Examples
        --------
        >>> store = _example_store()   # a fresh folder for goland, velocity-multipoint
        >>> store.save("open_loop", {"speed_m_s": 166.9})
        >>> store.load("open_loop")
        {'speed_m_s': 166.9}
        """

        def write(tmp):
            with open(tmp, "wb") as stream:
                _pickler(stream).dump(value)

        atomic_write(self.folder / f"{name}.pkl", write)
        if name not in self._kept:
            self._kept.append(name)
        self._write_manifest()

    def fail(self, stage: str, error: BaseException) -> Path:
        """Write ``failed.json``: the stage that failed, its error and what is kept.

        Examples
        --------
        >>> store = _example_store()   # a fresh folder for goland, velocity-multipoint
        >>> import json
        >>> path = store.fail("certificate", RuntimeError("no convergence"))
        >>> json.loads(path.read_text())["stage"]
        'certificate'
        """
        text = json.dumps(
            {
                "stage": stage,
                "error": f"{type(error).__name__}: {error}",
                "kept": list(self._kept),
            },
            indent=1,
        )
        path = self.folder / _FAILED
        atomic_write(path, lambda tmp: tmp.write_text(text))
        return path

    def clear_failure(self) -> None:
        """Remove ``failed.json`` (the design ended).

        Examples
        --------
        >>> store = _example_store()   # a fresh folder for goland, velocity-multipoint
        >>> _ = store.fail("certificate", RuntimeError("no convergence"))
        >>> store.clear_failure()
        >>> (store.folder / "failed.json").exists()
        False
        """
        (self.folder / _FAILED).unlink(missing_ok=True)

    @property
    def kept(self) -> tuple:
        """The entries kept so far.

        Examples
        --------
        >>> store = _example_store()   # a fresh folder for goland, velocity-multipoint
        >>> store.save("open_loop", {"speed_m_s": 166.9})
        >>> store.kept
        ('open_loop',)
        """
        return tuple(self._kept)
