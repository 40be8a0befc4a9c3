"""The command line, ``vibro``: the parser and the simple commands (``main``), the shared
options (``args``), one module per larger command, and TOML config files (``config_file``).
"""
