if __name__ == "__main__":  # worker processes may re-import this module; only the parent runs the command
    import sys

    try:
        from .cli import main
    except KeyboardInterrupt:  # Ctrl-C while the libraries load: one line, as at any other moment
        print("\ninterrupted before the command started; nothing was written", file=sys.stderr)
        sys.exit(130)
    sys.exit(main())
