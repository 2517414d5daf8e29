"""Jinja2 templates for generated code and the report (a package so that
an installed copy of bact_symbolic carries them)."""
