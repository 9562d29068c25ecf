"""The numerical core: numpy and scipy only (no Pinocchio, meshcat or matplotlib).

structure (the data) -> elements (beam, continuous, superelement) -> assembly (tree map
and link matrices) -> condensation (closure elimination, the condensed formulation) ->
solvers (modal, Wittrick-Williams, statics).
"""
