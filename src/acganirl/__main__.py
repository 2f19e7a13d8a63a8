import sys

from acganirl.cli import main

sys.exit(main())
