"""frame-lammps: the ``lammps`` backend. frame scenes run on LAMMPS through its
Python module, in-process on one rank or on N ranks under ``mpiexec``.

>>> import frame
>>> backend = frame.make_backend("lammps")      # doctest: +SKIP
"""

__version__ = "0.1.0"
