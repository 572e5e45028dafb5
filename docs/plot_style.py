"""What the docs' figure scripts (plot_*.py) share: reading a table of a docs page, and the
common finish of a figure (grids, legends, title, saved as PNG)."""


def table_rows(path, header, width):
    """The cells of the rows of the markdown table in `path` whose header line starts with
    `header`: the rows of `width` cells, the separator row left out."""
    rows = []
    inside = False
    for line in open(path):
        if line.startswith(header):
            inside = True
            continue
        if inside and not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if inside and len(cells) == width and not set(cells[0]) <= set("-"):
            rows.append(cells)
    return rows


def finish(fig, axes, title, dst):
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(dst, dpi=120)
