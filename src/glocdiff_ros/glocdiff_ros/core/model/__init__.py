"""The GlocDiff network, one block per file (shapes in docstrings): depth module, context
attention and guidance MLP, conditional 1-D U-Net; diffusion.py holds the noise scheduler."""
