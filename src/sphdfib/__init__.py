"""sphdfib: weakly compressible delta-SPH with a direct-forcing immersed boundary."""

__version__ = "0.1.0"
