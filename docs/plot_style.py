"""What the docs' figure scripts (plot_*.py) share: reading a table of a docs page, and the
common finish of a figure (grids, legends, title, saved as PNG)."""
import re
import sys


def table_rows(path, header, width):
    """The cells of the rows of the markdown table in `path` whose header line starts with
    `header`, the separator row left out; every row must have `width` cells."""
    rows = []
    inside = False
    for number, line in enumerate(open(path), start=1):
        if line.startswith(header):
            inside = True
            continue
        if inside and not line.startswith("|"):
            break
        if not inside or re.fullmatch(r"\|(-+\|)+", line.strip()):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != width:
            sys.exit(f"{path}:{number}: {len(cells)} cells where the table has {width}")
        rows.append(cells)
    return rows


def finish(fig, axes, title, dst):
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(dst, dpi=120)
