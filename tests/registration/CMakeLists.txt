vobj_add_test(test_registration SOURCES test_initial_alignment.cpp test_register.cpp test_register_files.cpp
  LIBS vobj::registration)
# Real studies (../shared/data) and the generated phantoms: skipped with a message when absent.
if(TARGET vobj::io)
  vobj_add_test(test_registration_data SOURCES test_register_data.cpp LIBS vobj::registration vobj::io)
endif()
