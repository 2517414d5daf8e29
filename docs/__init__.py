"""Documentation pages (a package so that an installed copy of bact_symbolic
carries them): measured-data.md, the measured-data format."""
