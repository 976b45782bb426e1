"""Reading icons (SVG, SVGZ and bitmaps) and writing layered SVGs, reports and previews."""
