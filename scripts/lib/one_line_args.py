"""One-line usage errors for the Python scripts of scripts/ (imported, never run).

argparse's own error() prints the whole usage block and then "PROG: error: MESSAGE": two or more
lines, where every avface program and script says what went wrong in one line. Parser is
argparse.ArgumentParser with that one line instead: "PROG: MESSAGE (see --help)" on stderr, exit
2. A script imports it with
    sys.dont_write_bytecode = True
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), 'lib'))
    import one_line_args
and builds its parser as one_line_args.Parser(...). tests/cmd/scripts-help.sh checks each.
"""
import argparse
import sys


class Parser(argparse.ArgumentParser):
    def error(self, message):
        message = ' '.join(message.split())
        sys.stderr.write('%s: %s (see --help)\n' % (self.prog, message))
        sys.exit(2)
