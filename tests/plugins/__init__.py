"""Test-only plug-ins: methods that sleep, fail, hang or crash on purpose."""
