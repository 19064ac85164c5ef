"""The docs' tables, generated from the committed results files so that no number is typed by hand.

`blocks.py` says which file and columns each table shows; `render.py` writes the Markdown
between the `<!-- BEGIN GENERATED: name -->` markers of README.md and docs/*.md.
"""
