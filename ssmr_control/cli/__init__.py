"""Command line: ``ssmr <command>``. argparse only; the work is done in core and io."""
