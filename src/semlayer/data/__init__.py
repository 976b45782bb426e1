"""Dataset builders (segmentation, completion, benchmark cases) and icon-set readers."""
