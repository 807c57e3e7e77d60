"""CLI subcommands; each module adds one parser (see ``handover_sim.cli``)."""
