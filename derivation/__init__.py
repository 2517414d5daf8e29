"""The BACT system declared with bact_symbolic's symbolic machinery.

``bact`` declares the bodies, coordinates, surfaces and aerodynamic terms and
runs the derivation; ``generate`` turns the result into the modules of
``generated/``. Importing this package loads SymPy.
"""
