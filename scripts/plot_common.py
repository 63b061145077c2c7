"""Shared pieces of the plotting scripts: matplotlib without a display, and saving a figure
with a one-line error naming the file."""

import sys


def pyplot(prog):
    """matplotlib.pyplot on the Agg backend, or None after a one-line error on stderr."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"{prog}: matplotlib is not installed for this python3 "
              "(Debian: apt-get install python3-matplotlib)", file=sys.stderr)
        return None
    return plt


def save(fig, out, prog, dpi):
    """Writes fig to out; returns the exit status (0, or 1 after a one-line error)."""
    try:
        fig.savefig(out, dpi=dpi)
    except (OSError, ValueError) as err:
        print(f"{prog}: {out}: cannot write the plot: {err}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def labels(parser, text, names, what):
    """The comma-separated --labels TEXT, one per name (default: the names themselves);
    parser.error when the count differs. `what` names the items in the message."""
    result = text.split(",") if text else list(names)
    if len(result) != len(names):
        parser.error(f"--labels gives {len(result)} label(s) for {len(names)} {what}")
    return result
