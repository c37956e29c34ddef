def add_arguments(p):
    pass


def run(args, argv):
    raise SystemExit("todo")
