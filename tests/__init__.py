"""The test suite of synth: a package, so tests import shared fixtures as ``tests.fixtures``."""
