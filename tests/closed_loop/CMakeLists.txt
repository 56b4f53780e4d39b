# In-process closed loop of the controller core against the physics core (Bullet), on the
# dwarf_balance scenario's configs expanded as ./vh demo does (deploy/demo/demo.py).
vh_test(vh_closed_loop_dwarf_balance_test
  SOURCES dwarf_balance_test.cpp
  LIBS vh::inproc vh::physics_node yaml-cpp
  LABELS closed_loop
  TIMEOUT 300)
