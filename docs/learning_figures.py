"""The confusion matrix figure of docs/learning.md from ``antpoint evaluate --json`` output.

Run: antpoint evaluate --model paper.pt --dataset paper.h5 --json > paper_eval.json
     python docs/learning_figures.py paper_eval.json docs/learning_confusion.png
"""

from __future__ import annotations

import json
import sys

from antpoint.ml.plotting import plot_confusion


def main() -> None:
    evaluation, out = sys.argv[1], sys.argv[2]
    with open(evaluation) as fh:
        result = json.load(fh)
    c = result["classification"]
    title = f"fault kind, paper test split\naccuracy {c['accuracy']:.2%} of {c['n']} cases"
    plot_confusion(c, out, title=title)


if __name__ == "__main__":
    main()
