"""Reading icons (SVG, PNG, JPEG) and writing layered SVGs, reports and previews."""
