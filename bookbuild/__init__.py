"""The book's build tool: executes the chapter notebooks with papermill, caches them, builds the
HTML with Jupyter Book; the ``gmm-grasp`` command line. It imports nothing of the science."""
