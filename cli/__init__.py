"""The sarmission command line: parses arguments, calls the library, prints."""
