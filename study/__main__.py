if __name__ == "__main__":  # worker processes may re-import this module; only the parent runs the command
    import sys

    from .cli import main

    sys.exit(main())
