"""Analyses of the generated BACT model, one module each (imported on use,
so that a numeric command loads only what it needs):

- ``flutter``: flutter/divergence point, boundary over speed, V-g and root-locus data;
- ``equilibrium``: Eq 19 static equilibrium, pitch as measured (θ_T + θ);
- ``frequency``: frequency responses per degree of command (batched kernel ``evaluate``);
- ``turbulence``: RMS and PSD of the accelerometers in tunnel turbulence;
- ``sensitivity``: exact flutter and static-pitch sensitivities to every parameter;
- ``validation``: the paper's validation numbers (``paper``) next to ours;
- ``plots``: the figures, PNG and PDF, byte-reproducible.
"""
