"""Symbolic machinery: the pipeline from rigid bodies to generated code.

Only the derivation imports this subpackage; it is the one place SymPy is
loaded. The stages, in order:

    kinematics → energies, virtual_work → lagrange → reduction (small angles,
    stiff actuators) → aerodynamics → linear_forms (Eqs 18, 19, 22) →
    state_space (Eqs 22–25) → derivatives (for sensitivities) → codegen
"""
