from .apps.cli import main

if __name__ == "__main__":      # not when a worker process (ergoshort.core.shards) imports it
    raise SystemExit(main())
