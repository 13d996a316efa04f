# capture tests
