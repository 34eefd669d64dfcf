"""Bundled designs and data, named and cited (as PyBaMM's parameter sets carry their citations).

Each :class:`ParameterSet` is a design file shipped inside the package (``magswim/data/designs``,
read with :mod:`importlib.resources`, so it is there after a normal, non-editable install), the
publication its values come from, and the sample data that go with it::

    import magswim.parameter_sets as ps
    design = ps.design("paper-prototype")        # a magswim.Design
    print(ps.PARAMETER_SETS["paper-prototype"].citation)

``magswim init`` writes a set's design file, with its comments, and its data into a folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

from .errors import MagswimError

PAPER_CITATION = ("P. Valdastri, E. Sinibaldi, S. Caccavaro, G. Tortora, A. Menciassi and P. Dario, "
                  "\"A Novel Magnetic Actuation System for Miniature Swimming Robots\", IEEE Transactions on "
                  "Robotics")


@dataclass(frozen=True)
class ParameterSet:
    """A bundled design: its file in ``magswim/data/designs``, what it is, where its values come
    from, and the sample data files (in ``magswim/data``) that go with it."""

    name: str
    description: str
    citation: str
    data: tuple[str, ...] = ()

    @property
    def filename(self) -> str:
        return f"{self.name}.toml"


PARAMETER_SETS: dict[str, ParameterSet] = {
    "paper-prototype": ParameterSet(
        "paper-prototype",
        "the paper's robot: 4 PDMS flaps 20 x 10 x 1.5 mm, N42 3.18 x 3.18 x 1.59 mm magnets, a 4-magnet rotor at "
        "4 Hz; every value cites its section of the paper or says why it is assumed",
        PAPER_CITATION,
        data=("n42_3.18x3.18x1.59_repulsion.csv",),
    ),
    "short-stiff-flap": ParameterSet(
        "short-stiff-flap",
        "illustrative, not from a publication: the paper's robot with a 5 mm, 3 mm thick, 10 MPa flap, a 1 mm "
        "magnet and one rotor magnet at 0.5 Hz (solved in the quasi-static regime)",
        "illustrative; the tables it leaves at their defaults are the paper prototype's: " + PAPER_CITATION,
    ),
}


def _get(name: str) -> ParameterSet:
    try:
        return PARAMETER_SETS[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(str(name), PARAMETER_SETS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise MagswimError(f"parameter set: must be one of {', '.join(map(repr, PARAMETER_SETS))}; "
                           f"instead received {name!r}{hint}") from None


def _data_dir():
    return resources.files("magswim") / "data"


def design_text(name: str) -> str:
    """The design file of parameter set ``name``, comments included."""
    return (_data_dir() / "designs" / _get(name).filename).read_text(encoding="utf-8")


def data_text(filename: str) -> str:
    """A bundled sample data file (``magswim/data/<filename>``)."""
    return (_data_dir() / filename).read_text(encoding="utf-8")


def design(name: str = "paper-prototype"):
    """The :class:`magswim.Design` of parameter set ``name``."""
    from .design.io import loads_design

    return loads_design(design_text(name), name=name, where=f"parameter set {name!r}")


def files(name: str) -> dict[str, str]:
    """{file name: text} of what ``magswim init`` writes for ``name``: the design and its data."""
    ps = _get(name)
    out = {ps.filename: design_text(name)}
    for f in ps.data:
        out[f] = data_text(f)
    return out


__all__ = ["PAPER_CITATION", "PARAMETER_SETS", "ParameterSet", "data_text", "design", "design_text", "files"]
