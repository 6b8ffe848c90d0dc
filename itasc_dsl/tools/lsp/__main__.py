"""``python -m itasc_dsl.tools.lsp``: the language server over stdio (as ``itascc lsp``)."""

import sys

from . import main

sys.exit(main())
