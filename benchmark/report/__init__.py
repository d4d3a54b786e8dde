"""The report of a results folder: Markdown and a self-contained HTML page."""
