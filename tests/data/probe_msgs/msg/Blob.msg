# A stranger's message: a type only its own process knows.
uint32 seq
uint8[] data
