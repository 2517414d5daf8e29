"""The derivation report: LaTeX generated from templates and the derivation's
SymPy objects, built into a PDF for review.

    python -m bact_symbolic.report [--out DIR] [--check] [--pdf]

``build.render_all()`` gives the files of ``generated/report/``;
``build.build_pdf()`` runs latexmk. Importing this package loads SymPy (the
report is a derivation-time job).
"""
