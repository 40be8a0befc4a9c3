"""Studies that go with the paper: the contact-vs-penalty study (``contact``), the paper's
claims (``paper``), and its figures (``figures``).
"""
