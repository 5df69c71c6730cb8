"""``python -m palpate`` runs the command line."""

from .app.cli.main import main

if __name__ == "__main__":  # not when a child process (the live viewer) imports it
    raise SystemExit(main())
