"""Method plug-ins: one module a method; shared machinery lives in subpackages."""
