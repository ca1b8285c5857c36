"""The declarations of settings fields (:mod:`uamcts._params`), under the name the
experiments layer has always imported them by."""

from uamcts._params import Option, add_options, check_ranges, command_words, option_of, setting

__all__ = ["Option", "add_options", "check_ranges", "command_words", "option_of", "setting"]
