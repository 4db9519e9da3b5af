import sys

from rotcal.cli import main

sys.exit(main())
