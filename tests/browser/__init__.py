"""Browser tests of the HMI (a package, so its conftest does not shadow tests/conftest.py as ``conftest``)."""
