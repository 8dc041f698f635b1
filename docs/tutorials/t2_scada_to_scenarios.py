# %% [markdown]
# # t2_scada_to_scenarios

# %%
print(1)
