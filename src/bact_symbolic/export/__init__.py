"""Exports of the model for other tools.

- ``matlab``: MATLAB/Octave functions generated from a derivation (loads SymPy).
- ``mat``: the state space at given conditions as a MATLAB ``.mat`` file
  (numpy and scipy only).
"""
