import sys
from ricochet.cli import main
sys.exit(main())
