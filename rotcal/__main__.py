import sys

from rotcal.cli import console

sys.exit(console())
