import sys

from rotcal.cli import script

sys.exit(script())
