import sys

from stgat_hrl_ros.cli.main import main

sys.exit(main())
