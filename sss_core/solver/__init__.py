"""The voxel graph and the exact multi-source shortest optical paths on it (serial, bucket and
per-channel algorithms), with the seed each path starts from.

How a solve was chosen before issue 21 (the starting point of the one selection point)
    Four places decided, each knowing part of the rules:

    1. The backend: :func:`sss_core.backends.stages_for` gives the numba stages
       (``prepare_medium``, ``solve_medium``) or the GPU ones.
    2. The algorithm, in ``paths.prepare_medium``: ``heap`` when some channel's
       lightest edge h · min κ is 0 or its heaviest over lightest edge spans
       ``MAX_BUCKETS`` (2²²) buckets or more; else ``parallel`` when every
       channel's ring of buckets is at most ``buckets.MAX_RING_BUCKETS`` (256)
       long; else ``buckets``. An ``algorithm=`` argument (reachable only from
       tests and ``shortest_optical_paths``) forces one, refused in a sentence
       when it cannot run.
    3. Whole against split channels, in ``channels.solve_all_channels``: with C
       channels and W threads the first C - C % W run whole, one per thread,
       and the C % W left over are each cut into W slabs, unless there is one
       thread or fewer than ``channels.SPLIT_MIN_VOXELS`` (150 000) occupied
       voxels, when all run whole. The cut's axis comes from a closure
       (``owner``) that ``solve_medium`` hands back into ``Medium.slab_owner``.
    4. A fallback, in ``paths.solve_medium``: a split that does not settle
       within ``buckets.MAX_PHASES`` phases raises RuntimeError, and the solve
       is made again in one slab on one thread.

    The result recorded only the algorithm's name (``OpticalPaths.algorithm``),
    never why.
"""
