from glocdiff_ros.tools.cli import main

raise SystemExit(main())
