import sys

from barrierplan.cli import main

sys.exit(main())
