"""Flutter suppression: controllers, the closed loop, and what the BACT
program evaluated before every tunnel entry (one module each, imported on use):

- ``file``: the controller file (TOML or MATLAB ``.mat``), strictly validated;
- ``loop``: plant and controller closed, continuous or digital (ZOH, delay);
- ``flutter``: closed-loop flutter point and boundary, eigenvalues, frequency
  response, turbulence RMS, V-g and root-locus data;
- ``margins``: loop-at-a-time gain, phase and disk margins and the
  multivariable disk margin, from closed-loop eigenvalues;
- ``design``: LQG flutter-suppression design with python-control;
- ``plots``: the closed-loop figures; ``report_section``: the report's section.

Convention everywhere: u = K y exactly as written (no implied minus sign),
signals in the model's units (g, rad, ft).
"""
