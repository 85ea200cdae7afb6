"""Learned-policy architectures (import requires the ``rl`` extra: torch and stable-baselines3)."""

from siege_mj.policies.attention_sac import AttentionCritic, AttentionSACPolicy, PaperActor

__all__ = ["AttentionCritic", "AttentionSACPolicy", "PaperActor"]
