if __name__ == "__main__":  # worker processes may re-import this module; only the parent runs the command
    import os
    import sys

    try:
        from .cli import main
    except KeyboardInterrupt:  # Ctrl-C while the libraries load: one line, as at any other moment
        print("\ninterrupted before the command started; nothing was written", file=sys.stderr)
        sys.exit(130)
    status = main()
    if status == 130:
        # the Ctrl-C was reported in one line; a module whose import it cut may have left the interpreter
        # flagged as interrupted, and then Python ends by SIGINT instead of with this status
        import atexit

        atexit._run_exitfuncs()  # what a normal exit runs: joblib removes its temporary folders
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(status)
