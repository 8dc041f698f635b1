# %% [markdown]
# # t4_floris_yaml

# %%
print(1)
