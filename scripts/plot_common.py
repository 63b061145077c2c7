"""Shared pieces of the plotting scripts: matplotlib without a display, reading CSV lines and
input files with one-line errors naming the file, and saving a figure."""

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


def data_lines(path, error):
    """(line number, text) of every line of a CSV file that is neither blank nor a # comment;
    raises error (an exception type) naming the file when it cannot be opened."""
    try:
        handle = open(path, newline="", encoding="utf-8-sig")
    except OSError as err:
        raise error(f"{path}: cannot open: {err.strerror}") from None
    with handle:
        return [(n, line) for n, line in enumerate(handle, start=1)
                if line.strip() and not line.lstrip().startswith("#")]


def read_each(prog, reader, paths, error):
    """[reader(path) for path in paths], or None after printing the first one-line `error`."""
    try:
        return [reader(path) for path in paths]
    except error as err:
        print(f"{prog}: {err}", file=sys.stderr)
        return None
