"""Reading icons (SVG, SVGZ and bitmaps) and writing layered SVGs, reports and previews."""

# The file kinds that are read (and, for ``batch``, looked for in folders). Here, not in
# ``semlayer.batch``, so that one ``decompose`` call does not import the process pool.
BITMAP_SUFFIXES = (".png", ".jpg", ".jpeg", ".gif", ".bmp", ".webp", ".tif", ".tiff", ".ico", ".icns")
SUFFIXES = (".svg", ".svgz") + BITMAP_SUFFIXES
