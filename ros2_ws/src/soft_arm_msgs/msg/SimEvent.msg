# An event in a run (fault, policy change, rejected input), recorded in the bag next to the data.

uint8 INFO = 0
uint8 WARN = 1
uint8 ERROR = 2

std_msgs/Header header   # stamp: sim time at which the event happened
uint8 level              # INFO, WARN or ERROR
string source            # node name that raised the event
string code              # short machine-readable code, e.g. "command_timeout", "invalid_input", "blow_up"
string text              # human-readable description naming the field and the value
