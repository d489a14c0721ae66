"""The test kit: what the tests share instead of a copy in each file.

* :mod:`tests.support.controller`: the in-process controller tests' ways of loading and running
  a program.

Importing this package imports none of its modules; import what you use:
``from tests.support.controller import start``.
"""
