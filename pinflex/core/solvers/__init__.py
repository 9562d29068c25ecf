"""Solvers: the modal eigenproblem, the Wittrick-Williams count, static condensation."""
