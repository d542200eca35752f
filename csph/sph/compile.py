"""Compiler settings shared by the pair loops."""

# reorder and fuse floating-point operations (sums are reassociated, so loops vectorise), but keep
# NaN and infinity semantics so that the blow-up checks still see them
FASTMATH = {"reassoc", "contract", "nsz", "arcp"}
