"""The common finish of the docs' two-panel figures (plot_*.py): grids, legends, title,
saved as PNG."""


def finish(fig, axes, title, dst):
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(dst, dpi=120)
