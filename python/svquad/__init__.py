"""svquad from Python.

- ``svquad.mavlink``: the svquad MAVLink dialect for pymavlink (``from svquad.mavlink import
  svquad``), so that nobody has to run mavgen.
- ``svquad.mavproxy``: the MAVProxy module. MAVProxy's ``module load svquad`` imports this
  package and calls :func:`init`.
"""


def init(mpstate):
    """MAVProxy's entry point (``module load svquad``): the plates module."""
    from .mavproxy import SvquadModule

    return SvquadModule(mpstate)
