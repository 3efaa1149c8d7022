# Command-line behaviour: exit codes and one-line errors.
add_test(NAME Cli.VersionPrintsVersion COMMAND $<TARGET_FILE:vobj> --version)
set_tests_properties(Cli.VersionPrintsVersion PROPERTIES PASS_REGULAR_EXPRESSION "vobj ${PROJECT_VERSION}")
add_test(NAME Cli.UnknownSubcommandFails COMMAND $<TARGET_FILE:vobj> no-such-command)
set_tests_properties(Cli.UnknownSubcommandFails PROPERTIES WILL_FAIL TRUE)
add_test(NAME Cli.HelpListsSubcommands COMMAND $<TARGET_FILE:vobj> --help)
set_tests_properties(Cli.HelpListsSubcommands PROPERTIES PASS_REGULAR_EXPRESSION "Subcommands:")
