"""`python -m shadeonce`: the same command line as the `shadeonce` script."""
import sys

from .cli import main

sys.exit(main())
