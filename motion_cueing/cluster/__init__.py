# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Batch jobs on a Dask cluster: the multi-bag report, the tuner and the OMCT (no seed section).

Without a scheduler address the tools run on local worker processes as before; with
``--scheduler ADDRESS`` they hand the same pure jobs to ``dask.distributed`` workers.
"""

from motion_cueing.cluster.dask_jobs import (ClusterError, connect, DaskJobs,
                                             run_ordered)

__all__ = ['ClusterError', 'DaskJobs', 'connect', 'run_ordered']
