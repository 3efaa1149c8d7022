vobj_add_test(test_registration SOURCES test_initial_alignment.cpp LIBS vobj::registration)
