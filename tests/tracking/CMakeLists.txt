# tracking tests
