import sys

from knit_cli.main import main

sys.exit(main())
