"""`python -m softlab` runs the same CLI as the `softlab` console script."""

from softlab.cli.app import main

if __name__ == "__main__":
    main()
