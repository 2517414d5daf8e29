"""`python -m bact_symbolic.report`: regenerate (or check) the derivation report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bact_symbolic.derivation.generate import report_drift
from bact_symbolic.report import build
from bact_symbolic.report.latex import ReportError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        allow_abbrev=False,
        prog="python -m bact_symbolic.report",
        description="Write the derivation report's LaTeX and figures (and with --pdf, its PDF).",
    )
    parser.add_argument("--out", type=Path, default=None, help="report folder (default: generated/report)")
    parser.add_argument("--check", action="store_true", help="compare with the report folder instead of writing")
    parser.add_argument("--pdf", action="store_true", help="also build the PDF with latexmk (needs TeX Live)")
    parser.add_argument(
        "--pdf-if-available", action="store_true", help="build the PDF too if latexmk and pdflatex are installed"
    )
    parser.add_argument("--build-dir", type=Path, default=None, help="where latexmk runs (default: a temporary folder)")
    args = parser.parse_args(argv)
    output_dir = args.out or build.default_output_dir()
    pdf = args.pdf
    if args.pdf_if_available and not pdf:
        missing = build.missing_tex_tools()
        pdf = not missing
        if missing:
            print(f"note: {', '.join(missing)} not found, the PDF is not rebuilt (`make report` installs TeX)")
    try:
        files = build.render_all()
        if args.check:
            return _check(files, output_dir, pdf, args.build_dir)
        for path in build.write_outputs(files, output_dir):
            print(f"wrote {path}")
        if pdf:
            result = build.build_pdf(output_dir, args.build_dir)
            for path in build.write_outputs({build.PDF_NAME: result.pdf}, output_dir):
                print(f"wrote {path}")
    except ReportError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


def _check(files: dict, output_dir: Path, pdf: bool, build_dir: Path | None) -> int:
    diff = build.output_drift(files, output_dir)
    if pdf and not diff:
        result = build.build_pdf(output_dir, build_dir)
        diff = build.output_drift({build.PDF_NAME: result.pdf}, output_dir)
    return report_drift(diff, output_dir, "the report", "make report")


if __name__ == "__main__":
    sys.exit(main())
