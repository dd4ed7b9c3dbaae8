add_test(NAME dummy COMMAND true)
