"""builtin_interfaces/Time from and to integer nanoseconds."""

from builtin_interfaces.msg import Time


def stamp_of(ns):
    """builtin_interfaces/Time of an integer nanosecond count."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
