# floc-engine demo (see floc_engine_main.cc)
