"""ssw: social-safety-aware mapless navigation from 2D laser scans."""

__version__ = "0.1.0"
