"""Reports: bench and demo pages, Markdown/HTML tables, plots and video."""
