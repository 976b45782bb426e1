"""The learned refiner: a small convolutional network, run in numpy, that redraws each
part's hidden area once the layer order is known (weights shipped in the package)."""
