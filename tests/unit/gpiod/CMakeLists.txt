# GPIO driver tests on a fake chip (everywhere, also under qemu) and on a real chip where one exists.
cairn_add_test(cairn_test_gpiod
  SOURCES gpiod_gpio_test.cpp
  DEPS cairn_gpiod_core cairn_test_fakes ALLOC_GUARD)
if(CAIRN_HAVE_GPIOD)
  cairn_add_test(cairn_test_gpiod_real_chip
    SOURCES gpiod_real_chip_test.cpp
    DEPS cairn_gpiod cairn_clock LABELS unit hil)
endif()
