# A node's verdict on its last input: OK, or an error that names what and where.
# Published on /knit/status (reliable, transient-local, depth 1) so late joiners see the last one.
uint8 OK=0
uint8 WARN=1
uint8 ERROR=2

std_msgs/Header header   # stamp: wall time of the verdict
string node              # reporting node name
uint8 level              # OK, WARN or ERROR
string code              # short machine-readable code, e.g. "unknown_symbol", "nan_in_input"
string message           # human-readable, names what and where
string source            # file path, topic or "<text>" the input came from
uint32 line              # 1-based line in source (0 = not applicable)
uint32 column            # 1-based column in source (0 = not applicable)
uint64 generation        # generation of the last GOOD output still being served
