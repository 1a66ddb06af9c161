"""``python -m sphdfib`` runs the command line."""

from .cli import app

app()
